"""Exports a glTF model to binary FBX through Blender, for the FBX import tests.

    blender -b --factory-startup --python tools/make_fbx.py -- INPUT.gltf|.glb OUTPUT.fbx [PREFIX]

With PREFIX, the file is an animation file "without skin", as Mixamo ships them: the armature
alone (with the empties above it), every bone renamed PREFIX + its name (e.g. `mixamorig:`).

Blender (Debian's 3.4; never needed by CI) imports the glTF file and its FBX exporter writes
it out. Every glTF animation becomes one FBX animation stack of the same name, and FBX time 0
is glTF time 0, so the FBX file can be posed against its glTF source at the source's key
times:

- Blender's glTF importer makes one action per animated datablock (the armature, a mesh's
  shape keys) and one NLA track per glTF animation. Here each animation's strips are laid out
  one after another on the timeline, each covering action frames 0 to the animation's last
  key, and the exporter bakes one stack per armature strip (``bake_anim_use_nla_strips``,
  named after the strip: the glTF animation's name, or Anim_<index> for an unnamed one, as
  Blender's importer names it). Shape-key strips sit under the same frames, so their weights
  go into the same stack.
- A model without an armature (a morph-only mesh) has its shape-key action assigned and is
  exported as one stack named after the scene, renamed to the animation. Blender writes a blend
  channel's default weight as its value at the current frame: the glTF mesh's default weights
  are not carried over.
- Keys are baked at every frame at 24 frames per second (the rate of the repo's characters'
  keys) without simplification; bones keep the glTF joints' axes (``bone_heuristic='BLENDER'``,
  primary bone axis Y) and no leaf bones are added. Textures are embedded.

The output is reproducible for one Blender version: the header's creation time is fixed.
"""

import json
import math
import os
import struct
import sys

import numpy

# Debian's Blender 3.4 glTF importer still uses numpy.bool, which numpy 1.24 removed.
if "bool" not in vars(numpy):
    numpy.bool = bool

import datetime  # noqa: E402

import bpy  # noqa: E402
from io_scene_fbx import export_fbx_bin  # noqa: E402

FPS = 24


def gltf_json(path):
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        length = struct.unpack("<I", data[12:16])[0]
        return json.loads(data[20 : 20 + length])
    return json.loads(data)


def fixed_time_header(write_header):
    """The exporter's header writer with a fixed creation time, so the output is reproducible."""

    def write(root, scene_data, time=None):
        return write_header(root, scene_data, datetime.datetime(2026, 1, 1))

    return write


def main():
    args = sys.argv[sys.argv.index("--") + 1 :]
    if len(args) not in (2, 3):
        sys.exit("usage: blender -b --python tools/make_fbx.py -- INPUT OUTPUT.fbx [PREFIX]")
    source, output = args[:2]
    prefix = args[2] if len(args) == 3 else None
    # Blender's importer names an unnamed animation Anim_<index> (FBX stacks need a name).
    animations = gltf_json(source).get("animations", [])
    names = [a.get("name") or f"Anim_{i}" for i, a in enumerate(animations)]

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = FPS
    scene.render.fps_base = 1.0
    bpy.ops.import_scene.gltf(filepath=source, bone_heuristic="BLENDER")

    # The importer names each NLA track after its glTF animation, on every animated datablock.
    holders = []
    for ob in bpy.data.objects:
        if ob.animation_data:
            holders.append((ob, ob.animation_data))
        if ob.type == "MESH" and ob.data.shape_keys and ob.data.shape_keys.animation_data:
            holders.append((ob.data.shape_keys, ob.data.shape_keys.animation_data))
    armatures = [ob for ob in bpy.data.objects if ob.type == "ARMATURE"]

    use_strips = bool(armatures) and len(names) > 0
    if use_strips:
        # Each animation after the previous one on the timeline, covering action frames 0 to its
        # last key on every datablock it animates; one track per datablock, in the file's order.
        spans = {}
        offset = 1.0
        for name in names:
            actions = [s.action for _, ad in holders for t in ad.nla_tracks if t.name == name for s in t.strips]
            # Frames are baked at whole numbers: an end a rounding error short of one counts as
            # it, a fractional end is rounded up (the last key then holds to that frame).
            end = math.ceil(max((a.frame_range[1] for a in actions), default=0.0) - 1e-3)
            spans[name] = (offset, end)
            offset += end + 10.0
        for _, ad in holders:
            old = list(ad.nla_tracks)
            track = ad.nla_tracks.new()
            for name in names:
                found = [s for t in old if t.name == name for s in t.strips]
                if not found:
                    continue
                start, end = spans[name]
                strip = track.strips.new(name, int(start), found[0].action)
                strip.action_frame_start = 0.0
                strip.action_frame_end = end
                strip.scale = 1.0
                strip.repeat = 1.0
                strip.frame_start = start
                strip.frame_end = start + end
                strip.extrapolation = "NOTHING"
                strip.mute = False
                strip.name = name
            for t in old:
                ad.nla_tracks.remove(t)
            track.mute = False
            ad.action = None
        scene.frame_start = 1
        scene.frame_end = int(offset)
    elif names:
        if len(names) > 1:
            sys.exit("a model without an armature is exported with one animation only")
        end = 0.0
        for _, ad in holders:
            track = next((t for t in ad.nla_tracks if t.name == names[0]), None)
            if track and track.strips:
                ad.action = track.strips[0].action
                end = max(end, ad.action.frame_range[1])
            for t in list(ad.nla_tracks):
                ad.nla_tracks.remove(t)
        scene.frame_start = 0
        scene.frame_end = math.ceil(end - 1e-3)
        scene.name = names[0]

    # glTF images are packed into the .blend; the exporter embeds an image from its file, so
    # each is written beside the output for the export and removed after it.
    written = []
    for image in bpy.data.images:
        if image.packed_file:
            ext = ".jpg" if image.packed_file.data[:2] == b"\xff\xd8" else ".png"
            path = os.path.join(os.path.dirname(os.path.abspath(output)), image.name + ext)
            with open(path, "wb") as f:
                f.write(image.packed_file.data)
            written.append(path)
            image.unpack(method="REMOVE")
            image.filepath = path
            image.reload()

    export_fbx_bin.fbx_header_elements = fixed_time_header(export_fbx_bin.fbx_header_elements)
    if prefix is not None:
        renamed = {}
        for ob in bpy.data.objects:
            if ob.type == "ARMATURE":
                for bone in ob.data.bones:
                    renamed[bone.name] = prefix + bone.name
                    bone.name = prefix + bone.name
        # Renaming a bone from Python leaves the actions in NLA strips aimed at the old name.
        for action in bpy.data.actions:
            for fc in action.fcurves:
                for old, new in renamed.items():
                    fc.data_path = fc.data_path.replace(f'pose.bones["{old}"]', f'pose.bones["{new}"]')
    bpy.ops.export_scene.fbx(
        filepath=output,
        use_selection=False,
        object_types={"ARMATURE", "EMPTY"} if prefix is not None else {"ARMATURE", "MESH", "EMPTY"},
        add_leaf_bones=False,
        primary_bone_axis="Y",
        secondary_bone_axis="X",
        axis_forward="-Z",
        axis_up="Y",
        apply_unit_scale=True,
        apply_scale_options="FBX_SCALE_NONE",
        mesh_smooth_type="OFF",
        use_mesh_modifiers=False,
        bake_anim=bool(names),
        bake_anim_use_all_bones=True,
        bake_anim_use_nla_strips=use_strips,
        bake_anim_use_all_actions=False,
        bake_anim_force_startend_keying=True,
        bake_anim_step=1.0,
        bake_anim_simplify_factor=0.0,
        path_mode="COPY",
        embed_textures=True,
    )
    for path in written:
        os.remove(path)


if __name__ == "__main__":
    main()
