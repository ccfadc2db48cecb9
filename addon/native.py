"""Finding and checking the native module s3o_native, without ever failing the add-on.

Looked for inside the add-on package first (scripts/setup copies the built module there), then
as a top-level module on sys.path (e.g. PYTHONPATH=build/python while developing). A module built
for another Python is reported, not imported blindly: its file's ABI tag and its PYTHON_VERSION
must match the Python Blender runs.
"""
import glob
import importlib
import os
import sys
import sysconfig
from dataclasses import dataclass, field

PHASES = ("preprocess", "coarse", "fine", "reconstruct")
RUNNING_PYTHON = f"{sys.version_info.major}.{sys.version_info.minor}"
_HERE = os.path.dirname(os.path.abspath(__file__))


@dataclass
class Status:
    module: object = None
    ok: bool = False
    message: str = ""
    path: str = ""
    version: str = ""
    phases: list = field(default_factory=list)


_status = None


def _abi_tag(filename):
    """'cpython-311' from s3o_native.cpython-311-x86_64-linux-gnu.so, '' when the name has none."""
    parts = os.path.basename(filename).split(".")
    return next((p for p in parts[1:-1] if p.startswith("cpython-")), "")


def _python_of_tag(tag):
    digits = tag[len("cpython-"):].split("-")[0]
    return f"{digits[0]}.{digits[1:]}" if len(digits) >= 2 else "?"


def _check(mod, where):
    built_for = str(getattr(mod, "PYTHON_VERSION", "") or "")
    if built_for and built_for != RUNNING_PYTHON:
        return Status(message=f"s3o_native in {where} was built for Python {built_for}, but this "
                              f"Blender runs Python {RUNNING_PYTHON}; run scripts/setup to rebuild it.",
                      path=where)
    phases = [p for p in PHASES if callable(getattr(mod, p, None))]
    version = str(getattr(mod, "__version__", "?"))
    return Status(module=mod, ok=True, path=getattr(mod, "__file__", where) or where,
                  version=version, phases=phases,
                  message=f"s3o_native {version} loaded; this build offers: "
                          f"{', '.join(phases) if phases else 'no phases'}.")


def load(package=None, here=_HERE):
    """Status of the native module (never raises). package: the add-on's package name."""
    package = package or __package__
    own_tag = _abi_tag("x." + (sysconfig.get_config_var("SOABI") or "") + ".so")
    files = sorted(glob.glob(os.path.join(here, "s3o_native*.so")) +
                   glob.glob(os.path.join(here, "s3o_native*.pyd")))
    wrong = [f for f in files if _abi_tag(f) and own_tag and _abi_tag(f) != own_tag]
    errors = []
    local = [f for f in files if f not in wrong] + glob.glob(os.path.join(here, "s3o_native.py"))
    if package and local:
        try:
            return _check(importlib.import_module(package + ".s3o_native"), here)
        except Exception as e:  # noqa: BLE001 - a broken module must not break registration
            errors.append(f"{os.path.basename(local[0])}: {e}")
    if os.environ.get("S3O_NATIVE_NO_PATH") != "1":
        try:
            mod = importlib.import_module("s3o_native")
            return _check(mod, os.path.dirname(getattr(mod, "__file__", "") or "") or "sys.path")
        except ImportError as e:
            if getattr(e, "name", None) != "s3o_native":
                errors.append(str(e))
        except Exception as e:  # noqa: BLE001
            errors.append(str(e))
    if wrong and not errors:
        tag = _abi_tag(wrong[0])
        return Status(message=f"s3o_native in {here} was built for Python {_python_of_tag(tag)}, "
                              f"but this Blender runs Python {RUNNING_PYTHON}; run scripts/setup "
                              f"to rebuild it.", path=wrong[0])
    if errors:
        return Status(message=f"s3o_native could not be loaded ({errors[0]}); run scripts/setup "
                              f"to rebuild it.", path=here)
    return Status(message="The native module s3o_native is not installed, so phases cannot run; "
                          "run scripts/setup to build it (rigs can still be built from bundles).",
                  path=here)


def status(refresh=False):
    global _status
    if _status is None or refresh:
        _status = load()
    return _status


def forget():
    """Drop the cached status (unregister); the imported module itself stays in sys.modules."""
    global _status
    _status = None

