"""Registration leaves nothing behind, and the add-on copes without a usable native module.

blender -b --factory-startup --python-exit-code 1 --python blender_tests/test_register.py

- enable / disable / enable / disable: the registered classes, properties, keymaps, handlers,
  atexit callbacks and the add-on's preference entry are as before;
- no native module: it registers, the panel and the preferences say so, phases cannot run, a rig
  can still be built from a bundle;
- a module built for another Python (by its file's ABI tag, or by its PYTHON_VERSION), and a
  broken one: it registers and says which it is;
- a working stand-in with only preprocessing: the panel says which phases the build offers and
  the buttons of the others are off.
"""
import atexit
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import bpy  # noqa: E402

RUNNING = f"{sys.version_info.major}.{sys.version_info.minor}"

# atexit has no public listing (and _ncallbacks keeps unregistered slots), so count what the
# add-on registers and unregisters through wrappers.
_live_atexit = []
_register, _unregister = atexit.register, atexit.unregister


def _counting_register(fn, *a, **k):
    _live_atexit.append(fn)
    return _register(fn, *a, **k)


def _counting_unregister(fn):
    while fn in _live_atexit:
        _live_atexit.remove(fn)
    return _unregister(fn)


atexit.register, atexit.unregister = _counting_register, _counting_unregister


def snapshot():
    wm = bpy.context.window_manager
    handlers = {n: len(getattr(bpy.app.handlers, n)) for n in dir(bpy.app.handlers)
                if isinstance(getattr(bpy.app.handlers, n), list)}
    keymaps = sum(len(km.keymap_items) for km in wm.keyconfigs.addon.keymaps) \
        if wm.keyconfigs.addon else 0
    return {
        "types": {n for n in dir(bpy.types) if "S3O" in n.upper()},
        "scene_prop": hasattr(bpy.types.Scene, "s3o"),
        "wm_prop": hasattr(bpy.types.WindowManager, "s3o_progress"),
        "ops": set(dir(bpy.ops.s3o)) if hasattr(bpy.ops, "s3o") else set(),
        "handlers": handlers,
        "keymaps": keymaps,
        "atexit": len(_live_atexit),
        "prefs": "s3o" in bpy.context.preferences.addons,
    }


def native_text(s3o, context):
    panel = common.draw_panel(s3o.ui.S3O_PT_main, context).text()
    prefs = context.preferences.addons["s3o"].preferences
    pref_text = common.draw_panel(type(prefs), context).text()
    return panel, pref_text


def body(c):
    ctx = bpy.context
    before = snapshot()
    c.check(not before["types"] and not before["scene_prop"], "nothing of s3o before enabling")

    # 1. No native module.
    s3o = common.install_addon(native="none")
    during = snapshot()
    c.check({"S3O_PT_main", "S3O_PT_footage", "S3O_PT_phases", "S3O_PT_rig", "S3O_PT_export",
             "S3O_OT_run_phase", "S3O_OT_build_rig"} <= during["types"],
            f"panels and operators registered: {sorted(during['types'])}")
    c.check(during["scene_prop"] and during["wm_prop"], "scene settings and progress registered")
    c.check(during["prefs"], "preferences entry while enabled")
    st = s3o.native.status()
    c.check(not st.ok and "not installed" in st.message, f"status says not installed: {st.message}")
    panel, prefs = native_text(s3o, ctx)
    c.check("not installed" in panel.replace("\n", " "), f"the panel says so: {panel!r}")
    c.check("not installed" in prefs.replace("\n", " "), f"the preferences say so: {prefs!r}")
    c.check(not bpy.ops.s3o.run_phase.poll(), "phases cannot run without the module")
    try:
        bpy.ops.s3o.run_phase(phase="preprocess")
        c.check(False, "run_phase refuses without the module")
    except RuntimeError as e:
        c.check("not installed" in str(e), f"run_phase refuses with the reason: {e}")
    phases_panel = common.draw_panel(s3o.ui.S3O_PT_phases, ctx)
    c.check(all(not en for _, en in phases_panel.buttons("s3o.run_phase")) and
            len(phases_panel.buttons("s3o.run_phase")) == 4, "all four phase buttons are off")
    for cls in (s3o.ui.S3O_PT_footage, s3o.ui.S3O_PT_rig, s3o.ui.S3O_PT_export):
        common.draw_panel(cls, ctx)  # must not raise
    tmp = common.tmpdir("s3o-reg-")
    path = common.make_bundle(os.path.join(tmp, "b"), frames=4, chain=2, legs=1)
    c.check(bpy.ops.s3o.build_rig(bundle=path) == {"FINISHED"}, "a rig builds without the module")
    common.disable_addon()
    after = snapshot()
    for k in before:
        c.check(before[k] == after[k], f"after disabling, {k} is as before: {before[k]} vs {after[k]}")

    # 2. Enabling again and disabling again changes nothing either.
    common.install_addon(native="none")
    common.disable_addon()
    again = snapshot()
    c.check(again == before, f"second enable/disable leaves nothing: {again} vs {before}")

    # 3. A module file built for another Python (by its ABI tag).
    other = "cpython-312" if RUNNING != "3.12" else "cpython-313"
    s3o = common.install_addon(native="none", extra_files={
        f"s3o_native.{other}-x86_64-linux-gnu.so": b"\x7fELF not really"})
    st = s3o.native.status()
    want = f"built for Python {other[8]}.{other[9:]}"
    c.check(not st.ok and want in st.message and RUNNING in st.message,
            f"status names both Pythons: {st.message}")
    panel, prefs = native_text(s3o, ctx)
    c.check(want in panel.replace("\n", " ") and want in prefs.replace("\n", " "),
            f"panel and preferences say {want!r}")

    # 4. A module that says it was built for another Python.
    s3o = common.install_addon(native="none", extra_files={
        "s3o_native.py": common.fake_native(python="3.9")})
    st = s3o.native.status()
    c.check(not st.ok and "built for Python 3.9" in st.message, f"PYTHON_VERSION checked: {st.message}")
    c.check(not bpy.ops.s3o.run_phase.poll(), "no phases with a module for another Python")

    # 5. A broken module with the right tag.
    tag = __import__("sysconfig").get_config_var("EXT_SUFFIX")
    s3o = common.install_addon(native="none", extra_files={"s3o_native" + tag: b"garbage"})
    st = s3o.native.status()
    c.check(not st.ok and "could not be loaded" in st.message, f"broken module: {st.message}")

    # 6. A stand-in offering only preprocessing: the panel says so; coarse/fine/all are off.
    s3o = common.install_addon(native="none", extra_files={
        "s3o_native.py": common.fake_native(phases=("preprocess",))})
    st = s3o.native.status()
    c.check(st.ok and st.phases == ["preprocess"], f"status ok with phases {st.phases}")
    panel = common.draw_panel(s3o.ui.S3O_PT_main, ctx).text()
    c.check("Phases: preprocess" in panel, f"panel lists the phases offered: {panel!r}")
    buttons = {b[0].get("phase"): b[1] for b in
               common.draw_panel(s3o.ui.S3O_PT_phases, ctx).buttons("s3o.run_phase")}
    c.check(buttons == {"preprocess": True, "coarse": False, "fine": False, "all": False},
            f"only the preprocess button is on: {buttons}")
    common.forget_addon()
    final = snapshot()
    c.check(final == before, f"nothing left at the end: {final} vs {before}")
    common.rmtree(tmp)


common.run_test("test_register", body)
