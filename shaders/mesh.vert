#version 450
#include "mesh_skinned.glsl"
