"""Which native phases a request runs, with which arguments, and where their results go.

No bpy here: the modal operator and scripts/batch.py make their jobs with make_job().
"""
import os
import re

from . import cache, jobs

ORDER = ("preprocess", "coarse", "fine")
TARGETS = ("preprocess", "coarse", "fine", "all")

# Settings the add-on shows beyond the documented keyword arguments, with the names the native
# module may give them (passed only when the function's signature names them).
OPTIONAL_KWARGS = {
    "mesh_vertices": ("mesh_vertices", "vertices", "mesh_resolution"),
    "merge_threshold": ("merge_threshold", "t_o"),
}
BASE_KWARGS = ("working_size", "fps", "flow", "threads")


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
    """Keyword names in a pybind11 signature line ('f(a: int, b: str = ...) -> dict'), or None."""
    doc = getattr(fn, "__doc__", None) or ""
    name = getattr(fn, "__name__", "")
    m = re.search(re.escape(name) + r"\((.*?)\)\s*->", doc) if name else None
    if not m:
        return None
    if "**" in m.group(1):
        return None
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
            if key in settings:
                chosen = next((c for c in candidates if c in names), None)
                if chosen:
                    kwargs[chosen] = settings[key]
    return kwargs


def settings_for(phase, settings):
    """The settings a phase's result depends on, so changing t_o reruns the fine phase only."""
    keys = ["working_size", "fps", "flow"]
    if phase != "preprocess":
        keys.append("mesh_vertices")
    if phase in ("fine", "reconstruct"):
        keys.append("merge_threshold")
    return {k: settings.get(k) for k in keys}


def check_inputs(footage, masks):
    if not footage:
        raise InputPlanError("Choose the footage (a video file or a folder of frames) first.")
    if not masks:
        raise InputPlanError("Choose the masks (a folder of mask images or a mask video) first.")
    for what, p in (("footage", footage), ("masks", masks)):
        if not os.path.exists(p):
            raise InputPlanError(f"The {what} {p} does not exist.")


def input_path(path):
    """A frame or mask folder is given by any image in it, or by the folder itself."""
    path = os.path.abspath(os.path.expanduser(path)) if path else ""
    if path and os.path.isfile(path) and path.lower().endswith(IMAGE_EXTS):
        return os.path.dirname(path)
    return path


IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".exr", ".webp")


def make_job(native_mod, target, footage, masks, settings, cache_root, offered=None):
    """A jobs.Job running the phases of target on the inputs, cached under cache_root.

    Returns (job, bundle_dir): bundle_dir is where the last phase writes its bundle (None when
    the last phase is preprocessing).
    """
    footage, masks = input_path(footage), input_path(masks)
    check_inputs(footage, masks)
    offered = offered if offered is not None else [p for p in ("preprocess", "coarse", "fine",
                                                               "reconstruct")
                                                   if callable(getattr(native_mod, p, None))]
    names = plan(target, offered)
    version = str(getattr(native_mod, "__version__", "?"))
    steps, bundle_dir = [], None
    for phase in names:
        key = cache.run_key(phase, footage, masks, settings_for(phase, settings), version)
        folder = cache.run_dir(cache_root, phase, key)
        fn = getattr(native_mod, phase)
        need_bundle = phase != "preprocess"
        bundle_dir = folder if need_bundle else bundle_dir
        steps.append(jobs.Step(
            name=phase, fn=fn,
            kwargs=phase_kwargs(fn, phase, footage, masks, settings, cache_root, folder),
            cached=(lambda folder=folder, nb=need_bundle: cache.load_done(folder, nb)),
            done=(lambda result, folder=folder, phase=phase: _record(folder, phase, result))))
    cancelled, inputs = native_error_types(native_mod)
    token = native_mod.CancelToken() if hasattr(native_mod, "CancelToken") else jobs.PyCancelToken()
    job = jobs.Job(steps, token=token, cancelled_types=cancelled, input_error_types=inputs)
    return job, bundle_dir


def _record(folder, phase, result):
    info = dict(result) if isinstance(result, dict) else {"result": result}
    info["phase"] = phase
    if phase != "preprocess":
        info.setdefault("bundle", folder)
    info.setdefault("from_cache", False)  # the native side may have answered from its cache
    cache.mark_done(folder, info)
    return info


def native_error_types(mod):
    cancelled = tuple(t for t in [getattr(mod, "Cancelled", None)] if isinstance(t, type))
    inputs = tuple(t for t in [getattr(mod, "InputError", None)] if isinstance(t, type))
    return cancelled, inputs + (InputPlanError,)
