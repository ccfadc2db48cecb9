"""Settings of scripts/render_groundtruth, shared by the launcher (which checks them before
starting Blender) and the Blender-side main. Plain Python: no bpy, no numpy."""
import argparse
import os

ENGINES = {"workbench": "BLENDER_WORKBENCH", "eevee": "BLENDER_EEVEE"}


class OptionsError(Exception):
    """A setting the user gave is wrong; one sentence naming it."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise OptionsError(f"{message} (see scripts/render_groundtruth --help).")


def build_parser(prog="scripts/render_groundtruth"):
    p = _Parser(prog=prog, description=(
        "Render footage with exact ground truth in Blender: the built-in quadruped creature or a "
        "captured mesh sequence (.npz with vertices (T, N, 3) and faces (F, 3)), seen by a moving "
        "camera. Writes frames, masks, meta.json, keypoints.json and groundtruth/ in the layout of "
        "../shared/data/davis/<seq> (scripts/lib/s3o_render/README.md)."))
    p.add_argument("--subject", required=True, help="'creature' or the path of a mesh-sequence .npz")
    p.add_argument("--frames", type=int, required=True, help="number of frames to render")
    p.add_argument("--sweep", type=float, required=True,
                   help="degrees the camera travels around the subject over the clip (0 to 360)")
    p.add_argument("--seed", type=int, default=0, help="creature proportions, gait and textures (default 0)")
    p.add_argument("--size", default="854x480", help="WIDTHxHEIGHT in pixels (default 854x480)")
    p.add_argument("--video", action="store_true", help="write the frames as video.mp4 instead of frames/")
    p.add_argument("--out", required=True, help="output folder (replaced when it holds an earlier render)")
    p.add_argument("--fps", type=float, default=24.0, help="frame rate (default 24)")
    p.add_argument("--zoom", type=float, default=1.0,
                   help="focal length at the last frame over that at the first (default 1: no zoom)")
    p.add_argument("--elevation", type=float, default=15.0, help="camera height angle in degrees (default 15)")
    p.add_argument("--azimuth", type=float, default=0.0,
                   help="camera angle around the subject at mid-clip, degrees; 0 = its right side (default 0)")
    p.add_argument("--background", choices=["ground", "plain"], default="ground",
                   help="a textured ground plane under a plain sky, or the plain sky only (default ground)")
    p.add_argument("--engine", choices=sorted(ENGINES), default="workbench", help="render engine (default workbench)")
    p.add_argument("--keypoint-every", type=int, default=5,
                   help="annotate keypoints on every K-th frame (default 5, about as DAVIS/BADJA do)")
    p.add_argument("--alpha", action="store_true",
                   help="RGBA frames with a transparent background (needs --background plain; for tests)")
    p.add_argument("--blend", help="also save the scene as this .blend file")
    return p


def parse_size(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise OptionsError(f"--size {text!r} must be WIDTHxHEIGHT, for example 854x480.")
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise OptionsError(f"--size {text!r} must be between 16x16 and 8192x8192.")
    return w, h


def check(a):
    """Raises OptionsError naming the first bad setting; fills a.width, a.height, a.engine_id."""
    a.width, a.height = parse_size(a.size)
    if a.subject != "creature":
        if not a.subject.endswith(".npz"):
            raise OptionsError(f"--subject {a.subject!r} must be 'creature' or a .npz mesh sequence.")
        if not os.path.isfile(a.subject):
            raise OptionsError(f"--subject {a.subject} does not exist.")
    if not 1 <= a.frames <= 100000:
        raise OptionsError(f"--frames {a.frames} must be at least 1.")
    if not 0 <= a.sweep <= 360:
        raise OptionsError(f"--sweep {a.sweep} must be between 0 and 360 degrees.")
    if not 0.25 <= a.zoom <= 4:
        raise OptionsError(f"--zoom {a.zoom} must be between 0.25 and 4.")
    if not -10 <= a.elevation <= 80:
        raise OptionsError(f"--elevation {a.elevation} must be between -10 and 80 degrees.")
    if not 1 <= a.fps <= 1000:
        raise OptionsError(f"--fps {a.fps} must be between 1 and 1000.")
    if a.keypoint_every < 1:
        raise OptionsError(f"--keypoint-every {a.keypoint_every} must be at least 1.")
    if a.alpha and a.background != "plain":
        raise OptionsError("--alpha needs --background plain (a ground plane is never transparent).")
    if a.alpha and a.video:
        raise OptionsError("--alpha cannot be combined with --video.")
    a.engine_id = ENGINES[a.engine]
    return a


def parse(argv, prog="scripts/render_groundtruth"):
    return check(build_parser(prog).parse_args(argv))


def to_argv(a):
    """The arguments that reproduce a checked namespace (for the Blender-side main)."""
    out = ["--subject", a.subject, "--frames", str(a.frames), "--sweep", repr(a.sweep), "--seed", str(a.seed),
           "--size", f"{a.width}x{a.height}", "--out", a.out, "--fps", repr(a.fps), "--zoom", repr(a.zoom),
           "--elevation", repr(a.elevation), "--azimuth", repr(a.azimuth), "--background", a.background,
           "--engine", a.engine, "--keypoint-every", str(a.keypoint_every)]
    if a.alpha:
        out.append("--alpha")
    if a.blend:
        out += ["--blend", a.blend]
    return out
