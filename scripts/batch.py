"""S3O from the command line, inside Blender: footage and masks in, .blend (and .glb, .fbx) out.

One clip:
  blender -b --python scripts/batch.py -- --footage X --masks Y --out result.blend
  blender -b --python scripts/batch.py -- --footage X --box X0,Y0,X1,Y1 [--box-frame N]
          [--strokes S.json] --out ...
          [--glb result.glb] [--fbx result.fbx] [--bundle B] [--cache DIR] [settings]
Every clip of a folder (each subfolder with frames/ or a video, and masks/ or a mask video; a
bundle/ folder in it is used instead of running the phases), skipping those already converted:
  blender -b --python scripts/batch.py -- --folder DIR --out-dir OUT [--glb] [--fbx] [--force]

--bundle B builds the rig from an existing bundle without running any phase (then --footage and
--masks are optional and only put the footage behind the camera). Phase results are cached in
s3o_cache beside the output .blend unless --cache says otherwise.

Exit codes as the s3o CLI's: 0 ok, 2 bad input, 1 internal failure (130 interrupted). Errors are
one sentence on stderr, starting "batch: error:". In folder mode the other clips still convert,
and the exit code is that of the worst failure.
"""
import argparse
import importlib.util
import json
import os
import sys
import time

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class BatchError(Exception):
    def __init__(self, message, code=EXIT_INPUT):
        super().__init__(message)
        self.code = code


def say(msg):
    print(f"batch: {msg}", flush=True)


def error_line(msg):
    msg = " ".join(str(msg).split())
    if not msg.endswith((".", "!", "?")):
        msg += "."
    print(f"batch: error: {msg}", file=sys.stderr, flush=True)


# --- the add-on's code ---------------------------------------------------------------------------
def load_addon():
    """The add-on package as s3o: already loaded, else this repository's addon/, else installed."""
    mod = sys.modules.get("s3o")
    if mod is not None:
        return mod
    init = os.path.join(REPO, "addon", "__init__.py")
    if os.path.exists(init):
        spec = importlib.util.spec_from_file_location(
            "s3o", init, submodule_search_locations=[os.path.dirname(init)])
        mod = importlib.util.module_from_spec(spec)
        sys.modules["s3o"] = mod
        spec.loader.exec_module(mod)
        return mod
    import s3o  # the installed add-on
    return s3o


def native_module(s3o):
    st = s3o.native.status()
    dev = os.path.join(REPO, "build", "python")
    if not st.ok and os.path.isdir(dev) and dev not in sys.path:
        sys.path.append(dev)  # a developer's build, before scripts/setup copied it
        st = s3o.native.status(refresh=True)
    return st


# --- arguments -----------------------------------------------------------------------------------
class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise BatchError(f"{message[0].upper()}{message[1:]} (see --help)")


def parse(argv):
    p = Parser(prog="blender -b --python scripts/batch.py --",
               description="Reconstruct rigged, animated models from video inside Blender.")
    p.add_argument("--footage", help="video file or folder of frames")
    p.add_argument("--masks", help="folder of mask images or a mask video")
    p.add_argument("--box", help="instead of --masks: X0,Y0,X1,Y1 (pixels of the footage) around "
                                 "the subject on one frame; the masks are made from it")
    p.add_argument("--box-frame", type=int, default=0, help="the frame (0-based) of --box")
    p.add_argument("--strokes", help="with --box: a JSON file of strokes correcting the masks, a "
                                     "list of {frame, points [[x, y], ...], foreground, radius} "
                                     "in pixels of the footage")
    p.add_argument("--out", help="the .blend to write")
    p.add_argument("--glb", nargs="?", const=True, default=None,
                   help="also write a glTF binary (a path; in folder mode no value)")
    p.add_argument("--fbx", nargs="?", const=True, default=None,
                   help="also write an FBX (a path; in folder mode no value)")
    p.add_argument("--bundle", help="build from this bundle folder instead of running phases")
    p.add_argument("--folder", help="convert every clip in this folder")
    p.add_argument("--out-dir", help="folder mode: where <clip>.blend (.glb, .fbx) go")
    p.add_argument("--force", action="store_true", help="folder mode: redo converted clips")
    p.add_argument("--cache", help="cache folder (default: s3o_cache beside the output)")
    p.add_argument("--phases", default="all", choices=["coarse", "fine", "all"],
                   help="the last phase to run (default all)")
    p.add_argument("--working-size", type=int, default=480)
    p.add_argument("--subject-size", type=int, default=55,
                   help="raise the working resolution (up to the original) until the subject is "
                        "at least this many pixels across in nine frames of ten (0 = never)")
    p.add_argument("--fps", type=float, default=None, help="frame rate of a frame folder")
    p.add_argument("--flow", default="dis")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--mesh-vertices", type=int, default=2000)
    p.add_argument("--merge-threshold", type=float, default=0.99, help="skeleton granularity t_o")
    p.add_argument("--rest-prior", type=float, default=0.0,
                   help="hold each bone near its rest pose where the footage does not show it "
                        "move (0 = off)")
    p.add_argument("--texture", type=float, default=10.0,
                   help="weight of the footage's colours in the motion and shape fit (0 = off)")
    p.add_argument("--limb-plane", type=float, default=15.0,
                   help="hold the mirrored limbs to bending in the body's plane of symmetry "
                        "(0 = off)")
    p.add_argument("--midline-plane", type=float, default=0.0,
                   help="hold the bones without a mirror (spine, neck, head, tail) to bending in "
                        "the body's plane of symmetry (0 = off, the default)")
    p.add_argument("--laplacian", type=float, default=8.0,
                   help="hold the mesh smooth while the fit refines it: lower lets the fit fold "
                        "the surface (8, the default; 1 crumples it)")
    p.add_argument("--near-legs-by-image", dest="near_by_image", action="store_true",
                   help="coarse phase: lift nearer the camera the leg of each mirrored pair whose "
                        "foot is lower and whose branch is longer in the image (off by default)")
    p.add_argument("--no-lift-hypotheses", dest="lift_hypotheses", action="store_false",
                   help="fine phase: fit from the one lift only (by default, where the image puts "
                        "the other leg of a mirrored pair nearer the camera, both are fitted and "
                        "the one that matches the footage better is kept)")
    p.add_argument("--canonical-frame", type=int, default=-1,
                   help="coarse phase: the frame (0-based) whose outline is lifted to the 3D "
                        "skeleton, a side view (-1, the default, chooses it among the side views)")
    p.add_argument("--anchor", default="ROOT", choices=["ROOT", "CAMERA"],
                   help="what stays fixed in the Blender world")
    args = p.parse_args(argv)
    if args.folder:
        if not args.out_dir:
            raise BatchError("Folder mode needs --out-dir for the converted clips.")
        if args.out or args.footage or args.masks or args.bundle:
            raise BatchError("Folder mode takes --folder and --out-dir, not --out, --footage, "
                             "--masks or --bundle.")
        for flag in ("glb", "fbx"):
            if getattr(args, flag) not in (None, True):
                raise BatchError(f"In folder mode --{flag} takes no path; files go to --out-dir.")
        if not os.path.isdir(args.folder):
            raise BatchError(f"The folder {args.folder} does not exist.")
    else:
        if not args.out:
            raise BatchError("Say where the result goes with --out result.blend.")
        if not args.out.lower().endswith(".blend"):
            raise BatchError(f"The output {args.out} must end in .blend.")
        if args.box is not None and args.masks:
            raise BatchError("Give either --masks or --box, not both.")
        if not args.bundle and not (args.footage and (args.masks or args.box is not None)):
            raise BatchError("Give --footage and --masks or --box (or --bundle to build from a "
                             "bundle).")
        for flag, ext in (("glb", ".glb"), ("fbx", ".fbx")):
            value = getattr(args, flag)
            if value is True:
                setattr(args, flag, os.path.splitext(args.out)[0] + ext)
            elif value is not None and not value.lower().endswith(ext):
                raise BatchError(f"The --{flag} output {value} must end in {ext}.")
    if args.box is not None:
        try:
            args.box = tuple(float(v) for v in args.box.split(","))
        except ValueError:
            args.box = ()
        if len(args.box) != 4:
            raise BatchError("--box must be four numbers X0,Y0,X1,Y1 in pixels of the footage.")
    if args.box_frame < 0:
        raise BatchError("--box-frame must be a frame index, 0 or more.")
    if args.strokes is not None:
        if args.box is None:
            raise BatchError("--strokes correct the masks made from --box; give --box too.")
        try:
            with open(args.strokes) as f:
                value = json.load(f)
        except OSError:
            raise BatchError(f"The strokes file {args.strokes} cannot be read.") from None
        except ValueError as e:
            raise BatchError(f"The strokes file {args.strokes} is not JSON: {e}") from None
        value = value.get("strokes") if isinstance(value, dict) else value
        if not isinstance(value, list):
            raise BatchError(f"The strokes file {args.strokes} must hold a list of strokes.")
        args.strokes = value
    if args.working_size < 64:
        raise BatchError("--working-size must be at least 64 pixels.")
    if not 0 <= args.subject_size <= 8192:
        raise BatchError("--subject-size must lie between 0 (never raise the resolution) and 8192 pixels.")
    if not 0.0 < args.merge_threshold < 1.0:
        raise BatchError("--merge-threshold must lie between 0 and 1.")
    if not 0.0 <= args.rest_prior <= 100.0:
        raise BatchError("--rest-prior must lie between 0 and 100.")
    for flag in ("texture", "limb_plane", "midline_plane", "laplacian"):
        if not 0.0 <= getattr(args, flag) <= 1000.0:
            raise BatchError(f"--{flag.replace('_', '-')} must lie between 0 and 1000.")
    if args.canonical_frame < -1:
        raise BatchError("--canonical-frame must be a frame index (from 0), or -1 to choose it.")
    if args.folder and args.canonical_frame >= 0:
        raise BatchError("--canonical-frame names a frame of one clip; it cannot go with --folder.")
    return args


def settings(args):
    return {"working_size": args.working_size, "subject_size": args.subject_size,
            "fps": args.fps, "flow": args.flow,
            "threads": args.threads, "mesh_vertices": args.mesh_vertices,
            "merge_threshold": args.merge_threshold, "rest_prior": args.rest_prior,
            "texture": args.texture, "limb_plane": args.limb_plane,
            "midline_plane": args.midline_plane, "laplacian": args.laplacian,
            "near_by_image": args.near_by_image, "lift_hypotheses": args.lift_hypotheses,
            "canonical_frame": args.canonical_frame if args.canonical_frame >= 0 else None}


# --- one clip ------------------------------------------------------------------------------------
def run_phases(s3o, args, footage, masks, cache_root, label):
    st = native_module(s3o)
    if not st.ok:
        raise BatchError(st.message, EXIT_INTERNAL)
    try:
        box = getattr(args, "box", None)
        job, bundle_dir = s3o.phases.make_job(st.module, args.phases, footage, masks,
                                              settings(args), cache_root, offered=st.phases,
                                              box=box, box_frame=getattr(args, "box_frame", 0),
                                              strokes=getattr(args, "strokes", None))
    except s3o.phases.InputPlanError as e:
        raise BatchError(str(e), EXIT_INPUT) from None
    except s3o.phases.PlanError as e:
        raise BatchError(str(e), EXIT_INTERNAL) from None
    job.start()
    last_print, last_step = 0.0, None
    try:
        while not job.finished:
            time.sleep(0.1)
            snap = job.snapshot()
            now = time.monotonic()
            if snap["step"] != last_step or now - last_print > 2.0:
                say(f"{label}{snap['phase'] or snap['step']} {snap['fraction'] * 100:.0f}% "
                    f"{snap['message']}")
                last_print, last_step = now, snap["step"]
    except KeyboardInterrupt:
        job.cancel()
        job.wait(10)
        raise BatchError("Interrupted; the phase was cancelled.", EXIT_INTERRUPTED) from None
    job.wait()
    snap = job.snapshot()
    if snap["state"] != "done":
        code = EXIT_INPUT if snap["error_kind"] == "input" else EXIT_INTERNAL
        raise BatchError(snap["error"] or snap["state"], code)
    if snap["from_cache"]:
        say(f"{label}from the cache: {', '.join(snap['from_cache'])}")
    last = job.results.get(job.steps[-1].name) or {}
    return (last.get("bundle") if isinstance(last, dict) else None) or bundle_dir


def convert(s3o, args, footage, masks, bundle_path, out, glb, fbx, label=""):
    """One clip to out (.blend) and the exports; raises BatchError."""
    t0 = time.perf_counter()
    out = os.path.abspath(out)
    folder = os.path.dirname(out)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise BatchError(f"The output folder {folder} cannot be made ({e.strerror}).") from None
    if not os.access(folder, os.W_OK):
        raise BatchError(f"The output folder {folder} is not writable.")
    for what, p in (("footage", footage), ("masks", masks)):
        if p and not os.path.exists(p):
            raise BatchError(f"The {what} {p} does not exist.")
    if not bundle_path:
        cache_root = os.path.abspath(args.cache) if args.cache else os.path.join(folder, "s3o_cache")
        bundle_path = run_phases(s3o, args, footage, masks, cache_root, label)
    try:
        b = s3o.bundle.read_bundle(bundle_path)
    except s3o.bundle.BundleError as e:
        raise BatchError(str(e)) from None

    bpy.ops.wm.read_homefile(use_empty=True)
    ctx = bpy.context
    clip = None
    if footage:
        try:
            clip = s3o.footage.load_clip(s3o.phases.input_path(footage))
        except s3o.footage.FootageError as e:
            raise BatchError(str(e)) from None
    name = s3o.footage.clip_name(footage) if footage else os.path.basename(
        os.path.normpath(bundle_path))
    r = s3o.rig.build(ctx, b, name=name, anchor=args.anchor, clip=clip)
    try:
        bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False)
    except RuntimeError as e:
        raise BatchError(f"Blender could not save {out} ({str(e).strip()}).", EXIT_INTERNAL) from None
    if not os.path.exists(out) or os.path.getsize(out) == 0:
        raise BatchError(f"Blender wrote nothing to {out}.", EXIT_INTERNAL)
    written = [out]
    for path, fn in ((glb, s3o.export.export_glb), (fbx, s3o.export.export_fbx)):
        if path:
            try:
                written.append(fn(ctx, r.armature, r.mesh, r.camera, path))
            except s3o.export.ExportError as e:
                raise BatchError(str(e), EXIT_INTERNAL) from None
    say(f"{label}wrote {', '.join(written)}: {b.bone_count} bones, {b.frame_count} frames, "
        f"{len(b.vertices)} vertices in {time.perf_counter() - t0:.1f} s")
    return written


# --- folder mode ---------------------------------------------------------------------------------
def find_clip(s3o, folder):
    """(footage, masks, bundle) of a clip folder; footage/masks None when only a bundle is given."""
    videos = s3o.footage.VIDEO_EXTS
    entries = sorted(os.listdir(folder))
    footage = masks = bundle = None
    if os.path.isdir(os.path.join(folder, "bundle")):
        bundle = os.path.join(folder, "bundle")
    if os.path.isdir(os.path.join(folder, "frames")):
        footage = os.path.join(folder, "frames")
    else:
        vids = [e for e in entries if e.lower().endswith(videos) and not e.lower().startswith("mask")]
        footage = os.path.join(folder, vids[0]) if vids else None
    if os.path.isdir(os.path.join(folder, "masks")):
        masks = os.path.join(folder, "masks")
    else:
        mvids = [e for e in entries if e.lower().endswith(videos) and e.lower().startswith("mask")]
        masks = os.path.join(folder, mvids[0]) if mvids else None
    if bundle is None and (footage is None or masks is None):
        raise BatchError(f"The clip folder {folder} needs frames/ (or a video) and masks/ "
                         f"(or a mask video), or a bundle/.")
    return footage, masks, bundle


def run_folder(s3o, args):
    root = os.path.abspath(args.folder)
    out_dir = os.path.abspath(args.out_dir)
    clips = [d for d in sorted(os.listdir(root)) if not d.startswith(".")
             and os.path.isdir(os.path.join(root, d)) and os.path.join(root, d) != out_dir]
    if not clips:
        raise BatchError(f"The folder {root} holds no clip folders.")
    failed, done, skipped = [], 0, 0
    for name in clips:
        out = os.path.join(out_dir, name + ".blend")
        glb = os.path.join(out_dir, name + ".glb") if args.glb else None
        fbx = os.path.join(out_dir, name + ".fbx") if args.fbx else None
        if not args.force and all(os.path.exists(p) for p in (out, glb, fbx) if p):
            say(f"{name}: converted already, skipped")
            skipped += 1
            continue
        try:
            footage, masks, bundle_path = find_clip(s3o, os.path.join(root, name))
            convert(s3o, args, footage, masks, bundle_path, out, glb, fbx, label=f"{name}: ")
            done += 1
        except BatchError as e:
            failed.append((name, e.code, str(e)))
            error_line(f"clip {name}: {e}")
        except Exception as e:  # noqa: BLE001 - one clip's crash must not stop the others
            failed.append((name, EXIT_INTERNAL, str(e)))
            error_line(f"clip {name}: internal failure ({type(e).__name__}: {e})")
    say(f"{done} converted, {skipped} skipped, {len(failed)} failed of {len(clips)} clips")
    if not failed:
        return EXIT_OK
    return EXIT_INTERNAL if any(code == EXIT_INTERNAL for _, code, _ in failed) else \
        max(code for _, code, _ in failed)


def main(argv):
    try:
        args = parse(argv)
        s3o = load_addon()
        if args.folder:
            return run_folder(s3o, args)
        convert(s3o, args, os.path.abspath(args.footage) if args.footage else None,
                os.path.abspath(args.masks) if args.masks else None,
                os.path.abspath(args.bundle) if args.bundle else None,
                args.out, args.glb, args.fbx)
        return EXIT_OK
    except BatchError as e:
        error_line(e)
        return e.code
    except Exception as e:  # noqa: BLE001 - an internal failure, said in one sentence
        import traceback
        traceback.print_exc()
        error_line(f"Internal failure ({type(e).__name__}: {e})")
        return EXIT_INTERNAL


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    code = main(argv)
    sys.stdout.flush()
    sys.stderr.flush()
    sys.exit(code)
