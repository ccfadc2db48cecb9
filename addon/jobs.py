"""A job: native phases run one after another in a worker thread, watched from Blender's timer.

No bpy here: the modal operator and the batch script poll the same object, and tests drive it
without a window. The native functions release the GIL while they work and call progress with
the GIL held, so the worker's progress callback only stores numbers under a lock.
"""
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

PENDING, RUNNING, DONE, FAILED, CANCELLED = "pending", "running", "done", "failed", "cancelled"
OWN_PHASE = {"reconstruct": "fine"}  # the progress phase whose fractions are a step's own


class Cancelled(Exception):
    """Raised by Python stand-ins for native work when their token is cancelled."""


class PyCancelToken:
    """Same interface as s3o_native.CancelToken, for work that is not native (and tests)."""

    def __init__(self):
        self._event = threading.Event()

    def cancel(self):
        self._event.set()

    @property
    def cancelled(self):
        return self._event.is_set()


@dataclass
class Step:
    """One phase: fn(**kwargs, progress=..., cancel=token) -> result.

    cached: called first; a non-None result means the phase is done already and fn is skipped.
    done: called with fn's result on success (e.g. to write the cache marker); returns the result.
    """
    name: str
    fn: Callable
    kwargs: dict = field(default_factory=dict)
    cached: Optional[Callable[[], Any]] = None
    done: Optional[Callable[[Any], Any]] = None


class Job:
    def __init__(self, steps, token=None, cancelled_types=(), input_error_types=()):
        self.steps = list(steps)
        self.token = token if token is not None else PyCancelToken()
        self._cancelled_types = tuple(cancelled_types) + (Cancelled,)
        self._input_types = tuple(input_error_types)
        self._lock = threading.Lock()
        self._thread = None
        self.state = PENDING
        self.step_index = 0
        self.step_name = self.steps[0].name if self.steps else ""
        self.phase = ""            # the phase name the native side last reported
        self.fraction = 0.0        # overall, 0..1, never decreases
        self.step_fraction = 0.0
        self.message = ""
        self.error = ""
        self.error_kind = ""       # "input" or "internal"
        self.results = {}          # step name -> result
        self.from_cache = []       # step names skipped because they were done already
        self.updates = 0           # progress callbacks received
        self.started_at = None
        self.ended_at = None

    # --- worker side -------------------------------------------------------------------------
    def _progress(self, phase, fraction, message):
        try:
            f = min(max(float(fraction), 0.0), 1.0)
        except (TypeError, ValueError):
            f = 0.0
        if f != f:  # NaN from the other side must not poison the bar
            f = 0.0
        n = max(len(self.steps), 1)
        with self._lock:
            self.phase = str(phase)
            # A phase runs the ones before it first (reused from the cache, or made again, as
            # the fine phase makes the other lift's coarse model): their reports say what is
            # happening, but only the step's own phase moves the bar, else it would reach the
            # step's end before the step's own work began. "reconstruct" ends with "fine".
            if self.phase in (self.step_name, OWN_PHASE.get(self.step_name)):
                self.step_fraction = f
                self.fraction = max(self.fraction, (self.step_index + f) / n)
            self.message = str(message)
            self.updates += 1

    def run(self):
        """Run every step in the calling thread; returns the final state."""
        with self._lock:
            self.state = RUNNING
            self.started_at = time.monotonic()
        n = max(len(self.steps), 1)
        try:
            for i, step in enumerate(self.steps):
                with self._lock:
                    self.step_index, self.step_name, self.step_fraction = i, step.name, 0.0
                    self.fraction = max(self.fraction, i / n)
                if self.token.cancelled:
                    raise Cancelled()
                result = step.cached() if step.cached else None
                if result is not None:
                    with self._lock:
                        self.from_cache.append(step.name)
                        self.message = f"{step.name}: done already (cached)"
                else:
                    result = step.fn(**step.kwargs, progress=self._progress, cancel=self.token)
                    if self.token.cancelled:  # the work ended on its own but the user said stop
                        raise Cancelled()
                    if step.done:
                        result = step.done(result)
                with self._lock:
                    self.results[step.name] = result
                    self.fraction = max(self.fraction, (i + 1) / n)
            final, error, kind = DONE, "", ""
        except self._cancelled_types:
            final, error, kind = CANCELLED, "Cancelled.", ""
        except self._input_types as e:
            final, error, kind = FAILED, _sentence(e), "input"
        except Exception as e:  # noqa: BLE001 - a crash in a phase must reach the user, not Blender
            final, error, kind = FAILED, _sentence(e), "internal"
        with self._lock:
            self.state, self.error, self.error_kind = final, error, kind
            self.ended_at = time.monotonic()
            if final == DONE:
                self.message = "Done."
        return final

    # --- Blender side ------------------------------------------------------------------------
    def start(self):
        self._thread = threading.Thread(target=self.run, name="s3o-job", daemon=True)
        with self._lock:
            self.state = RUNNING
        self._thread.start()
        return self

    def cancel(self):
        self.token.cancel()

    def wait(self, timeout=None):
        """Join the worker; True when it has ended."""
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return self.finished

    @property
    def finished(self):
        return self.state in (DONE, FAILED, CANCELLED)

    @property
    def alive(self):
        return self._thread is not None and self._thread.is_alive()

    @property
    def seconds(self):
        if self.started_at is None:
            return 0.0
        return (self.ended_at or time.monotonic()) - self.started_at

    def snapshot(self):
        with self._lock:
            return {"state": self.state, "step": self.step_name, "step_index": self.step_index,
                    "steps": len(self.steps), "phase": self.phase, "fraction": self.fraction,
                    "step_fraction": self.step_fraction, "message": self.message,
                    "error": self.error, "error_kind": self.error_kind, "updates": self.updates,
                    "from_cache": list(self.from_cache), "seconds": self.seconds}

    def status_line(self):
        s = self.snapshot()
        if s["state"] == RUNNING:
            label = s["phase"] or s["step"]
            return (f"S3O {label} ({s['step_index'] + 1}/{s['steps']}): {s['fraction'] * 100:.0f}%"
                    f"  {s['message']}  (Esc cancels)")
        if s["state"] == FAILED:
            return f"S3O: {s['error']}"
        return f"S3O: {s['state']} after {s['seconds']:.1f} s."


def _sentence(e):
    text = str(e).strip() or type(e).__name__
    return text if text.endswith((".", "!", "?")) else text + "."
