#version 450
// The skinned mesh pass that also stores each vertex's grid position, read back to check it.
#define RECORD_POSITIONS
#include "mesh_skinned.glsl"
