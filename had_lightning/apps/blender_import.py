"""Run inside Blender: import a BVH of ours with the axes it was written for, optionally save a .blend.

    blender --python had_lightning/apps/blender_import.py -- take.bvh             # opens it
    blender -b --python had_lightning/apps/blender_import.py -- take.bvh out.blend  # saves it

(``python -m had_lightning blender take.bvh [--out take.blend]`` finds this file and runs it.)
It needs only Blender's own Python (it never imports had_lightning). It carries the one fix
Debian's Blender 3.4 needs: its BVH importer opens files with mode ``'rU'``, which Python
3.11 removed (``ValueError: invalid mode: 'rU'``); the fix drops the ``U`` and does nothing on
a Blender whose importer is already right. Import settings: scale 1 (our BVH is in metres),
forward -Z, up Y, frame 1 first, the file's frame rate as the scene's.
"""

import builtins
import sys

import bpy


def _patch_importer() -> None:
    """Make the BVH importer's ``open(path, 'rU')`` work on Python >= 3.11."""
    import io_anim_bvh.import_bvh as importer

    def open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    if sys.version_info >= (3, 11):
        importer.open = open_without_u


def import_bvh(path: str) -> "bpy.types.Object":
    _patch_importer()
    bpy.ops.import_anim.bvh(filepath=path, global_scale=1.0, axis_forward="-Z", axis_up="Y", frame_start=1,
                            use_fps_scale=False, update_scene_fps=True, update_scene_duration=True,
                            rotate_mode="NATIVE")
    return next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")


def main(argv: list[str]) -> None:
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    if not args:
        raise SystemExit("usage: blender [-b] --python blender_import.py -- TAKE.bvh [OUT.blend]")
    if bpy.app.background:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    else:  # an interactive session: clear the default scene's cube, camera and light
        for obj in list(bpy.context.scene.objects):
            bpy.data.objects.remove(obj, do_unlink=True)
    arm = import_bvh(args[0])
    print(f"imported {args[0]}: {len(arm.pose.bones)} bones, frames {bpy.context.scene.frame_start}-"
          f"{bpy.context.scene.frame_end} at {bpy.context.scene.render.fps} fps")
    if len(args) > 1:
        bpy.ops.wm.save_as_mainfile(filepath=args[1])
        print(f"saved {args[1]}")


if __name__ == "__main__":
    main(sys.argv)
