"""Which native phases a request runs, with which arguments, and where their results go.

No bpy here: the modal operator and scripts/batch.py make their jobs with make_job().
"""
import os
import re

from . import cache, jobs

ORDER = ("preprocess", "coarse", "fine")
MASKS_STEP = "masks"  # made from a box when the user gives one instead of mask files
TARGETS = ("preprocess", "coarse", "fine", "all")
MASKS_ONLY = "masks"  # make_job's target that makes the masks from the box and nothing else

# Settings the add-on shows beyond the documented keyword arguments, with the names the native
# module may give them (passed only when the function's signature names them).
OPTIONAL_KWARGS = {
    "mesh_vertices": ("mesh_vertices", "vertices", "mesh_resolution"),
    "merge_threshold": ("merge_threshold", "t_o"),
    "rest_prior": ("rest_prior",),
    "texture": ("texture",),
    "limb_plane": ("limb_plane",),
    "midline_plane": ("midline_plane",),
    "laplacian": ("laplacian",),
    "near_by_image": ("near_by_image",),
    "lift_hypotheses": ("lift_hypotheses",),
    "canonical_frame": ("canonical_frame",),
}
ANY_KWARGS = "**"  # accepted_kwargs of a function taking **kwargs: the first name of each
BASE_KWARGS = ("working_size", "subject_size", "fps", "flow", "threads")


class PlanError(Exception):
    """The request cannot run with this build or these inputs; one sentence."""


class InputPlanError(PlanError):
    """The request cannot run because of the user's input (a missing file, no footage chosen)."""


def plan(target, offered):
    """Phase names to run, in order, for a button (target) given the phases the build offers."""
    offered = set(offered)
    if target not in TARGETS:
        raise InputPlanError(f"Unknown phase {target!r}; choose one of {', '.join(TARGETS)}.")
    if target == "all":
        if {"preprocess", "coarse", "fine"} <= offered:
            return ["preprocess", "coarse", "fine"]
        if "reconstruct" in offered:
            return ["reconstruct"]
        target = "fine"
    steps = list(ORDER[:ORDER.index(target) + 1])
    missing = [p for p in steps if p not in offered]
    if missing:
        have = ", ".join(sorted(offered)) or "no phases"
        raise PlanError(f"This build of s3o_native has no {missing[0]} phase (it offers {have}); "
                        f"update and rebuild it with scripts/setup.")
    return steps


def accepted_kwargs(fn):
    """Keyword names in a pybind11 signature line ('f(a: int, b: str = ...) -> dict'),
    ANY_KWARGS when it ends in **kwargs (the native phases: they check the names themselves),
    or None."""
    doc = getattr(fn, "__doc__", None) or ""
    name = getattr(fn, "__name__", "")
    m = re.search(re.escape(name) + r"\((.*?)\)\s*->", doc) if name else None
    if not m:
        return None
    if "**" in m.group(1):
        return ANY_KWARGS
    return set(re.findall(r"(?:^|,\s*)\*?(\w+)\s*:", m.group(1)))


def phase_kwargs(fn, phase, footage, masks, settings, cache_root, out):
    kwargs = {"footage": footage, "masks": masks, "cache": cache.native_dir(cache_root)}
    for k in BASE_KWARGS:
        if k in settings:
            kwargs[k] = settings[k]
    if phase != "preprocess":
        kwargs["out"] = out
        names = accepted_kwargs(fn) or set()
        for key, candidates in OPTIONAL_KWARGS.items():
            if settings.get(key) is not None:  # None: the library's own choice
                chosen = (candidates[0] if names == ANY_KWARGS
                          else next((c for c in candidates if c in names), None))
                if chosen:
                    kwargs[chosen] = settings[key]
    return kwargs


def settings_for(phase, settings):
    """The settings a phase's result depends on, so changing t_o reruns the fine phase only."""
    keys = ["working_size", "subject_size", "fps", "flow"]
    if phase != "preprocess":
        keys += ["mesh_vertices", "near_by_image"]  # coarse settings: fine starts from its result
    if phase in ("fine", "reconstruct"):
        keys += ["merge_threshold", "rest_prior", "texture", "limb_plane", "midline_plane", "laplacian",
                 "lift_hypotheses"]
    out = {k: settings.get(k) for k in keys}
    if phase != "preprocess" and settings.get("canonical_frame") is not None:
        # only when chosen by hand, so that the automatic choice keeps its cached runs
        out["canonical_frame"] = settings["canonical_frame"]
    return out


def canonical_note(summary):
    """What a coarse or fine summary says of the frame it lifted: 'Lifted frame 58 (side views
    56, 57, 58, 59).', or '' when it says nothing of it."""
    if not isinstance(summary, dict) or not isinstance(summary.get("canonical_frame"), int):
        return ""
    coarse = summary.get("coarse") if isinstance(summary.get("coarse"), dict) else summary
    views = coarse.get("canonical_candidates")
    text = f"Lifted frame {summary['canonical_frame']}"
    if isinstance(views, list) and views:
        text += " (side views " + ", ".join(str(v) for v in views) + ")"
    return text + "."


def check_inputs(footage, masks, box=None):
    if not footage:
        raise InputPlanError("Choose the footage (a video file or a folder of frames) first.")
    if box is None and not masks:
        raise InputPlanError("Choose the masks (a folder of mask images or a mask video) first, "
                             "or mark the subject with a box.")
    for what, p in (("footage", footage),) + ((("masks", masks),) if box is None else ()):
        if not os.path.exists(p):
            raise InputPlanError(f"The {what} {p} does not exist.")
    if box is not None:
        check_box(box)


def check_box(box):
    """A box (x0, y0, x1, y1) in original pixels must enclose something."""
    try:
        x0, y0, x1, y1 = (float(v) for v in box)
    except (TypeError, ValueError):
        raise InputPlanError("The box must be four numbers x0, y0, x1, y1 in pixels.") from None
    if not (x1 > x0 + 1 and y1 > y0 + 1):
        raise InputPlanError(f"The box ({x0:.0f}, {y0:.0f}) to ({x1:.0f}, {y1:.0f}) covers nothing; "
                             "drag a rectangle around the subject.")
    return x0, y0, x1, y1


def input_path(path):
    """A frame or mask folder is given by any image in it, or by the folder itself."""
    path = os.path.abspath(os.path.expanduser(path)) if path else ""
    if path and os.path.isfile(path) and path.lower().endswith(IMAGE_EXTS):
        return os.path.dirname(path)
    return path


IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".exr", ".webp")


def check_strokes(strokes):
    """The correcting strokes as the native `masks` takes them (see box.drag_to_stroke): a
    list of {"frame", "points", "foreground", "radius"}; InputPlanError with a sentence."""
    out = []
    for i, s in enumerate(strokes or [], 1):
        try:
            pts = [[float(p[0]), float(p[1])] for p in s["points"]]
            stroke = {"frame": int(s["frame"]), "points": pts,
                      "foreground": bool(s.get("foreground", True)),
                      "radius": float(s.get("radius", 5.0))}
        except (KeyError, TypeError, ValueError, IndexError):
            raise InputPlanError(f"Stroke {i} is not a stroke (frame, points, foreground, "
                                 "radius); clear the strokes and paint them again.") from None
        if not pts or stroke["frame"] < 0 or not stroke["radius"] > 0:
            raise InputPlanError(f"Stroke {i} has no points, a negative frame or no width; clear "
                                 "the strokes and paint them again.")
        out.append(stroke)
    return out


def masks_step(native_mod, footage, box, box_frame, settings, cache_root, version, strokes=None):
    """The step that makes the masks from a box (corrected by `strokes`, check_strokes), and
    the mask folder it writes."""
    fn = getattr(native_mod, "masks", None)
    if not callable(fn):
        raise PlanError("This build of s3o_native cannot make masks from a box; give mask files, "
                        "or update and rebuild it with scripts/setup.")
    x0, y0, x1, y1 = check_box(box)
    strokes = check_strokes(strokes)
    seg = {"box": [round(v, 2) for v in (x0, y0, x1, y1)], "box_frame": int(box_frame),
           "working_size": settings.get("working_size"), "flow": settings.get("flow")}
    if strokes:
        seg["strokes"] = strokes  # only when there are some: keys of stroke-free runs stay
    key = cache.run_key(MASKS_STEP, footage, "", seg, version)
    folder = cache.run_dir(cache_root, MASKS_STEP, key)
    out = os.path.join(folder, "masks")
    kwargs = {"footage": footage, "out": out, "box": seg["box"], "box_frame": seg["box_frame"]}
    if strokes:
        kwargs["strokes"] = strokes
    for k in ("working_size", "flow", "threads"):
        if settings.get(k) is not None:
            kwargs[k] = settings[k]
    step = jobs.Step(
        name=MASKS_STEP, fn=fn, kwargs=kwargs,
        cached=(lambda: cache.load_done(folder, False) if os.path.isdir(out) else None),
        done=(lambda result: _record(folder, MASKS_STEP, result)))
    return step, out, "box:" + key


def make_job(native_mod, target, footage, masks, settings, cache_root, offered=None, box=None,
             box_frame=0, strokes=None):
    """A jobs.Job running the phases of target on the inputs, cached under cache_root.

    With a box (x0, y0, x1, y1 in original pixels, on frame box_frame, 0-based) instead of
    masks, the job's first step makes the masks from it (native `masks`, corrected by the
    `strokes` painted over the footage, check_strokes), and the phases read those; target
    MASKS_ONLY makes the masks alone, to look at them. Returns (job, bundle_dir): bundle_dir
    is where the last phase writes its bundle (None when the last phase is preprocessing or
    there is none).
    """
    if target == MASKS_ONLY and box is None:
        raise InputPlanError("Making the masks needs the subject's box: choose Masks From: Box "
                             "and Mark Subject first.")
    footage = input_path(footage)
    masks = input_path(masks) if box is None else ""
    check_inputs(footage, masks, box)
    offered = offered if offered is not None else [p for p in ("preprocess", "coarse", "fine",
                                                               "reconstruct")
                                                   if callable(getattr(native_mod, p, None))]
    names = [] if target == MASKS_ONLY else plan(target, offered)
    version = str(getattr(native_mod, "__version__", "?"))
    steps, bundle_dir = [], None
    masks_key = None
    if box is not None:
        step, masks, masks_key = masks_step(native_mod, footage, box, box_frame, settings,
                                            cache_root, version, strokes)
        steps.append(step)
    for phase in names:
        key = cache.run_key(phase, footage, masks, settings_for(phase, settings), version,
                            masks_signature=masks_key)
        folder = cache.run_dir(cache_root, phase, key)
        fn = getattr(native_mod, phase)
        need_bundle = phase != "preprocess"
        bundle_dir = folder if need_bundle else bundle_dir
        kwargs = phase_kwargs(fn, phase, footage, masks, settings, cache_root, folder)
        if box is not None and phase != "preprocess":
            kwargs["masks_from_box"] = True  # made masks are fitted with their own loss
        steps.append(jobs.Step(
            name=phase, fn=fn,
            kwargs=kwargs,
            cached=(lambda folder=folder, nb=need_bundle: cache.load_done(folder, nb)),
            done=(lambda result, folder=folder, phase=phase: _record(folder, phase, result))))
    cancelled, inputs = native_error_types(native_mod)
    token = native_mod.CancelToken() if hasattr(native_mod, "CancelToken") else jobs.PyCancelToken()
    job = jobs.Job(steps, token=token, cancelled_types=cancelled, input_error_types=inputs)
    return job, bundle_dir


def _record(folder, phase, result):
    info = dict(result) if isinstance(result, dict) else {"result": result}
    info["phase"] = phase
    if phase not in ("preprocess", MASKS_STEP):
        info.setdefault("bundle", folder)
    info.setdefault("from_cache", False)  # the native side may have answered from its cache
    cache.mark_done(folder, info)
    return info


def native_error_types(mod):
    cancelled = tuple(t for t in [getattr(mod, "Cancelled", None)] if isinstance(t, type))
    inputs = tuple(t for t in [getattr(mod, "InputError", None)] if isinstance(t, type))
    return cancelled, inputs + (InputPlanError,)
