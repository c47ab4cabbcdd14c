"""An exported controller folder, compiled with the system C compiler and called from Python.

:class:`CompiledController` compiles ``fj_controller.c`` of a folder written by
:func:`~flexjoint.export.c_code.export_c` with the flags the real-time build uses
(:data:`CFLAGS`), together with a small adapter of flexjoint's own (:data:`SIL_SOURCE`)
into a shared library, and loads it with :mod:`ctypes`. Its methods call the exported
functions one by one (for tests and checks); :meth:`CompiledController.loop_controller`
hands the simulation loop a function pointer that runs one control period of the C
controller (reference, observer, command), so that the software-in-the-loop simulation
calls the compiled C from the compiled loop, not from Python.

The compiler is ``$CC`` or ``cc``; without one, :class:`CompilerError` says so. The build is the
one of the rigid body's compiled terms (:func:`flexjoint._ccode.load_library`): kept in
``$FLEXJOINT_CACHE`` (default ``~/.cache/flexjoint``) under a hash of the folder's C files, the
adapter and the flags, so a folder is compiled once.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np

from .._ccode import compiler, load_library
from .._checks import FloatArray
from .._input import read_json
from ..design.gains import Gains
from ..errors import CompilerError, ModelFileError, ValidationError
from .c_code import HEADER, MANIFEST, SOURCE
from .compiled_collision import CollisionEstimate, CompiledCollision, adapter, estimate_of

__all__ = ["CFLAGS", "SIL_SOURCE", "CompiledController", "CompilerError", "compiler"]

_DERIVATIVES = ("q_d", "dq_d", "ddq_d", "dddq_d")

#: The flags of the real-time build: the exported code compiles cleanly with all of them.
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")

#: One control period of the exported controller as the simulation loop calls it: set the
#: reference of period ``k`` (a position, or a tracking state), then the command, with or
#: without the friction observer; ``out[0:n]`` is ``u_m``, ``out[n:2n]`` the friction estimate ``-r``.
SIL_SOURCE = r"""
#include <stddef.h>
#include <stdint.h>
#include "fj_controller.h"

typedef struct {
    fj_controller c;
    fj_observer o;
#ifdef FJ_FEEDFORWARD
    fj_feedforward f;
#endif
    const double *q_d;     /* (N, FJ_N) reference positions, or NULL */
    const double *states;  /* (N, 6 FJ_N): q_d, theta_d, dtheta_d, ddtheta_d, tau_d, dtau_d; or NULL */
    const double *derivatives;  /* (N, 4 FJ_N): q_d and its first three derivatives (the C feed-forward) */
    int friction_feedforward;   /* the feed-forward's friction flag */
    int observer;
    int status;            /* the first non-zero return code, 0 while none */
} fj_sil;

size_t fj_sil_size(void) { return sizeof(fj_sil); }
size_t fj_sil_controller_size(void) { return sizeof(fj_controller); }
size_t fj_sil_observer_size(void) { return sizeof(fj_observer); }
#ifdef FJ_FEEDFORWARD
size_t fj_sil_feedforward_size(void) { return sizeof(fj_feedforward); }
void fj_sil_feedforward_friction(fj_feedforward *f, int on) { f->friction = on; }
#else
size_t fj_sil_feedforward_size(void) { return 0; }
#endif
int fj_sil_n(void) { return FJ_N; }
const char *fj_sil_fingerprint(void) { return FJ_MODEL_FINGERPRINT; }
const char *fj_sil_gains(void) { return FJ_GAINS_SHA256; }

void fj_sil_start(fj_sil *s, const double *q_d, const double *states, const double *derivatives, int observer,
                  int friction_feedforward)
{
    fj_init(&s->c);
    fj_observer_init(&s->o);
    s->q_d = q_d;
    s->states = states;
    s->derivatives = derivatives;
    s->friction_feedforward = friction_feedforward;
    s->observer = observer;
    s->status = 0;
}

int fj_sil_period(fj_sil *s, int64_t k, const double *y, double *out)
{
    int rc = FJ_OK;
    int i;
#ifdef FJ_FEEDFORWARD
    if (s->derivatives != NULL) {
        const double *row = s->derivatives + (ptrdiff_t)k * 4 * FJ_N;
        if (k == 0) {
            rc = fj_feedforward_start(&s->f, row, row + FJ_N, row + 2 * FJ_N, row + 3 * FJ_N);
            s->f.friction = s->friction_feedforward;
        }
        if (rc == FJ_OK) {
            rc = fj_feedforward_step(&s->f, &s->c, row, row + FJ_N, row + 2 * FJ_N, row + 3 * FJ_N);
        }
    } else
#endif
    if (s->states != NULL) {
        const double *row = s->states + (ptrdiff_t)k * 6 * FJ_N;
        rc = fj_set_reference_state(&s->c, row, row + FJ_N, row + 2 * FJ_N, row + 3 * FJ_N, row + 4 * FJ_N,
                                    row + 5 * FJ_N);
    } else if (s->q_d != NULL) {
        rc = fj_set_reference(&s->c, s->q_d + (ptrdiff_t)k * FJ_N);
    }
    if (rc == FJ_OK) {
        if (s->observer) {
            rc = fj_observer_command(&s->o, &s->c, y, y + FJ_N, y + 2 * FJ_N, y + 3 * FJ_N, out);
        } else {
            rc = fj_motor_command(&s->c, y, y + FJ_N, y + 2 * FJ_N, y + 3 * FJ_N, out);
        }
    }
    for (i = 0; i < FJ_N; ++i) {
        out[FJ_N + i] = s->observer ? -s->o.r[i] : 0.0;
    }
    if (rc != FJ_OK && s->status == 0) {
        s->status = rc;
    }
    return rc;
}
"""


def _vec(x: object, name: str, n: int) -> FloatArray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise ValidationError(name, f"shape ({n},)", f"shape {a.shape}")
    return a  # non-finite values are the C code's to report


class CompiledController:
    """The exported controller of ``directory``, compiled and loaded (module doc).

    Parameters
    ----------
    directory
        A folder written by :func:`~flexjoint.export.c_code.export_c` (with its ``fj_controller.json``).

    Attributes
    ----------
    n : int
        ``FJ_N``.
    gains : Gains
        The gains the code was made from (from the folder's manifest).
    model : dict
        ``{"name": ..., "fingerprint": ...}`` of the model it was made for.
    rate_hz, observer_bandwidth_hz : float
        The rate and observer bandwidth it was exported for [Hz].
    q_d, theta_d, u0 : numpy.ndarray, shape (n,)
        Views of the C struct ``fj_controller`` held by this object.

    Raises
    ------
    ModelFileError
        When the folder lacks the files or its manifest is unreadable.
    CompilerError
        Without a C compiler, or when the code does not compile with :data:`CFLAGS`.
    """

    def __init__(self, directory: str | Path) -> None:
        d = Path(directory)
        for name in (HEADER, SOURCE, MANIFEST):
            if not (d / name).is_file():
                raise ModelFileError(
                    str(d), "", f"not a folder written by 'flexjoint export-c': {name} is missing"
                )  # fmt: skip
        try:
            manifest = read_json(d / MANIFEST, "export manifest")
            self.gains = Gains.from_dict(manifest["gains"], str(d / MANIFEST))
            self.model: dict[str, str] = dict(manifest["model"])
            self.rate_hz = float(manifest["rate_hz"])
            self.observer_bandwidth_hz = float(manifest["observer_bandwidth_hz"])
            for key in ("rate_hz", "observer_bandwidth_hz"):
                v = getattr(self, key)
                if not (np.isfinite(v) and 0.0 < v <= 1e7):
                    raise ModelFileError(str(d / MANIFEST), key, f"expected a positive rate [Hz], got {v!r}")
        except ModelFileError:
            raise
        except (ValueError, KeyError, TypeError, OverflowError) as exc:
            raise ModelFileError(str(d / MANIFEST), "", f"not a readable export manifest ({exc})") from None
        self.directory = d
        self._adapter = adapter(manifest, HEADER)
        self.library, lib = self._compile()
        self._lib = lib
        p = ctypes.c_void_p
        for fname, args, res in (
            ("fj_init", [p], None), ("fj_set_reference", [p, p], ctypes.c_int),
            ("fj_set_reference_state", [p] * 7, ctypes.c_int), ("fj_motor_command", [p] * 6, ctypes.c_int),
            ("fj_observer_init", [p], None), ("fj_observer_command", [p] * 7, ctypes.c_int),
            ("fj_gravity_torque", [p, p], None), ("fj_sil_size", [], ctypes.c_size_t),
            ("fj_sil_controller_size", [], ctypes.c_size_t), ("fj_sil_observer_size", [], ctypes.c_size_t),
            ("fj_sil_n", [], ctypes.c_int), ("fj_sil_fingerprint", [], ctypes.c_char_p),
            ("fj_sil_gains", [], ctypes.c_char_p), ("fj_sil_start", [p, p, p, p, ctypes.c_int, ctypes.c_int], None),
            ("fj_sil_feedforward_size", [], ctypes.c_size_t),
            ("fj_sil_period", [p, ctypes.c_int64, p, p], ctypes.c_int),
        ):  # fmt: skip
            f = getattr(lib, fname)
            f.argtypes = args
            f.restype = res
        self.n = int(lib.fj_sil_n())
        if self.gains.n != self.n:
            raise ModelFileError(
                str(d / MANIFEST), "gains", f"gains for {self.gains.n} joints, the C code has {self.n}"
            )
        self.fingerprint = lib.fj_sil_fingerprint().decode()
        #: The folder holds the feed-forward (``export_c(..., feedforward=True)``, ``export-c --feedforward``)
        self.has_feedforward = manifest.get("feedforward") is not None
        if self.has_feedforward:
            for fname, args, res in (("fj_feedforward_start", [p] * 5, ctypes.c_int),
                                     ("fj_feedforward_step", [p] * 6, ctypes.c_int),
                                     ("fj_sil_feedforward_friction", [p, ctypes.c_int], None)):  # fmt: skip
                f = getattr(lib, fname)
                f.argtypes, f.restype = args, res
        self._f = np.zeros(max(1, -(-int(lib.fj_sil_feedforward_size()) // 8)))
        n = self.n
        # the C structs live in numpy buffers (8-byte aligned doubles), sized by the compiled code
        self._c = np.zeros(-(-int(lib.fj_sil_controller_size()) // 8))
        self._o = np.zeros(-(-int(lib.fj_sil_observer_size()) // 8))
        self.q_d, self.theta_d, self.u0 = self._c[:n], self._c[n : 2 * n], self._c[2 * n : 3 * n]
        self._u = np.zeros(n)
        self.init()
        self.observer_init()
        entry = manifest.get("collision")
        #: The exported collision observer (:class:`~.compiled_collision.CompiledCollision`), ``None`` without one
        self.collision = None if entry is None else CompiledCollision(lib, entry, tuple(manifest["joints"]),
                                                                      str(d / MANIFEST))  # fmt: skip

    def collision_estimate(self, result: Any) -> CollisionEstimate:
        """The exported collision observer on a simulated run's records: its estimate and detection against the
        run's (:meth:`~.compiled_collision.CompiledCollision.estimate`; software in the loop of the observer).

        Parameters
        ----------
        result
            A run with ``collision=`` the exported detection (a :class:`~flexjoint.simulation.result.SimulationResult`).

        Raises
        ------
        ValidationError
            Naming ``controller`` when the folder was exported without the observer, ``result`` for a run with
            another one.
        """
        return estimate_of(self.collision, self.directory, result)

    def _compile(self) -> tuple[Path, ctypes.CDLL]:
        """The folder's ``fj_controller.c`` (with its header) and :data:`SIL_SOURCE`, compiled with
        :data:`CFLAGS` (or taken from the cache) and loaded."""
        sources = {name: (self.directory / name).read_bytes().decode("utf-8", "surrogateescape")
                   for name in (SOURCE, HEADER)}  # fmt: skip
        return load_library(
            "controller", {**sources, "fj_sil.c": SIL_SOURCE, **self._adapter}, flags=CFLAGS,
            failure=f"{self.directory / SOURCE} does not compile with {' '.join(CFLAGS)}",
        )  # fmt: skip

    def designed_for(self, robot: Any) -> str | None:
        """``None`` when the code was made for ``robot`` (same fingerprint), else a sentence saying for which.

        Parameters
        ----------
        robot
            The robot the code is to run on (a :class:`~flexjoint.model.robot.FlexibleJointRobot`).
        """
        if self.fingerprint == robot.fingerprint:
            return None
        return (
            f"C code made for model {self.model.get('name')!r} (fingerprint {self.fingerprint}), "
            f"used with {robot.name!r} (fingerprint {robot.fingerprint})"
        )

    # ------------------------------------------------------------------ the exported functions
    def init(self) -> None:
        """``fj_init``: ``q_d = 0``."""
        self._lib.fj_init(self._c.ctypes.data)

    def set_reference(self, q_d: object) -> int:
        """``fj_set_reference`` [rad]; the return code (0 on success).

        Parameters
        ----------
        q_d
            Desired link position [rad], shape ``(n,)``.
        """
        return int(self._lib.fj_set_reference(self._c.ctypes.data, _vec(q_d, "q_d", self.n).ctypes.data))

    def set_reference_state(
        self, q_d: object, theta_d: object, dtheta_d: object, ddtheta_d: object, tau_d: object, dtau_d: object
    ) -> int:
        """``fj_set_reference_state`` (link coordinates [rad], [rad/s], [rad/s^2], [N m], [N m/s]).

        Parameters
        ----------
        q_d
            Desired link position [rad], shape ``(n,)``.
        theta_d, dtheta_d, ddtheta_d
            Motor position [rad], velocity [rad/s] and acceleration [rad/s^2] of the reference, link
            coordinates, shape ``(n,)`` each.
        tau_d, dtau_d
            Joint torque [N m] and its rate [N m/s] along the reference, shape ``(n,)`` each.
        """
        names = ("q_d", "theta_d", "dtheta_d", "ddtheta_d", "tau_d", "dtau_d")
        values = (q_d, theta_d, dtheta_d, ddtheta_d, tau_d, dtau_d)
        rows = [_vec(v, nm, self.n) for v, nm in zip(values, names, strict=True)]
        return int(self._lib.fj_set_reference_state(self._c.ctypes.data, *(r.ctypes.data for r in rows)))

    def _feedforward(self, name: str) -> Any:
        if not self.has_feedforward:
            raise ValidationError("controller", "a folder exported with the feed-forward (export-c --feedforward)",
                                  f"{self.directory} without it")  # fmt: skip
        return getattr(self._lib, name)

    def feedforward_start(self, q_d: object, dq_d: object, ddq_d: object, dddq_d: object) -> int:
        """``fj_feedforward_start`` with the reference's first sample (link coordinates [rad], [rad/s], [rad/s^2],
        [rad/s^3]); the return code.

        Parameters
        ----------
        q_d, dq_d, ddq_d, dddq_d
            The reference and its first three derivatives at the first sample, shape ``(n,)`` each.

        Raises
        ------
        ValidationError
            Naming ``controller`` for a folder exported without the feed-forward.
        """
        rows = [_vec(v, nm, self.n) for v, nm in zip((q_d, dq_d, ddq_d, dddq_d), _DERIVATIVES, strict=True)]
        return int(self._feedforward("fj_feedforward_start")(self._f.ctypes.data, *(r.ctypes.data for r in rows)))

    def feedforward_step(self, q_d: object, dq_d: object, ddq_d: object, dddq_d: object) -> int:
        """``fj_feedforward_step``: one control period's sample; sets the reference state of the controller held
        here (as :meth:`set_reference_state` would); the return code.

        Parameters
        ----------
        q_d, dq_d, ddq_d, dddq_d
            The reference and its first three derivatives at this period's sample, shape ``(n,)`` each.

        Raises
        ------
        ValidationError
            Naming ``controller`` for a folder exported without the feed-forward.
        """
        rows = [_vec(v, nm, self.n) for v, nm in zip((q_d, dq_d, ddq_d, dddq_d), _DERIVATIVES, strict=True)]
        step = self._feedforward("fj_feedforward_step")
        return int(step(self._f.ctypes.data, self._c.ctypes.data, *(r.ctypes.data for r in rows)))

    def set_feedforward_friction(self, on: bool) -> None:
        """The ``friction`` flag of the ``fj_feedforward`` struct held here (after :meth:`feedforward_start`).

        Parameters
        ----------
        on
            Add the friction feed-forward in the steps.
        """
        self._feedforward("fj_sil_feedforward_friction")(self._f.ctypes.data, int(bool(on)))

    @property
    def feedforward_state(self) -> FloatArray:
        """A copy of the ``fj_feedforward`` struct's memory (``tau``, ``F``, the flags)."""
        return self._f.copy()

    @property
    def controller_state(self) -> FloatArray:
        """A copy of the ``fj_controller`` struct's memory."""
        return self._c.copy()

    def _measurements(self, theta_m: object, dtheta_m: object, tau: object, dtau: object) -> list[FloatArray]:
        names = ("theta_m", "dtheta_m", "tau", "dtau")
        return [_vec(v, nm, self.n) for v, nm in zip((theta_m, dtheta_m, tau, dtau), names, strict=True)]

    def motor_command(self, theta_m: object, dtheta_m: object, tau: object, dtau: object) -> tuple[int, FloatArray]:
        """``fj_motor_command``: ``(return code, u_m)`` [N m], motor coordinates (a fresh array).

        Parameters
        ----------
        theta_m, dtheta_m
            Motor positions [rad] and velocities [rad/s], motor coordinates, shape ``(n,)``.
        tau, dtau
            Joint torques [N m] and their rates [N m/s], link coordinates, shape ``(n,)``.
        """
        ys = self._measurements(theta_m, dtheta_m, tau, dtau)
        u = np.empty(self.n)
        rc = self._lib.fj_motor_command(self._c.ctypes.data, *(y.ctypes.data for y in ys), u.ctypes.data)
        return int(rc), u

    def observer_init(self) -> None:
        """``fj_observer_init``."""
        self._lib.fj_observer_init(self._o.ctypes.data)

    def observer_command(self, theta_m: object, dtheta_m: object, tau: object, dtau: object) -> tuple[int, FloatArray]:
        """``fj_observer_command``: ``(return code, u_m)`` [N m]; advances the observer held here.

        Parameters
        ----------
        theta_m, dtheta_m
            Motor positions [rad] and velocities [rad/s], motor coordinates, shape ``(n,)``.
        tau, dtau
            Joint torques [N m] and their rates [N m/s], link coordinates, shape ``(n,)``.
        """
        ys = self._measurements(theta_m, dtheta_m, tau, dtau)
        u = np.empty(self.n)
        rc = self._lib.fj_observer_command(
            self._o.ctypes.data, self._c.ctypes.data, *(y.ctypes.data for y in ys), u.ctypes.data
        )
        return int(rc), u

    @property
    def observer_state(self) -> dict[str, FloatArray]:
        """Copies of ``p0``, ``integral`` and ``r`` of the observer held here."""
        n = self.n
        return {"p0": self._o[:n].copy(), "integral": self._o[n : 2 * n].copy(), "r": self._o[2 * n : 3 * n].copy()}

    def gravity(self, q: object) -> FloatArray:
        """``fj_gravity_torque``: ``g(q)`` [N m] as the C code computes it.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        g = np.empty(self.n)
        self._lib.fj_gravity_torque(_vec(q, "q", self.n).ctypes.data, g.ctypes.data)
        return g

    # ------------------------------------------------------------------ the simulation loop's view
    def loop_controller(
        self, q_d: FloatArray | None = None, states: FloatArray | None = None, *, observer: bool,
        derivatives: FloatArray | None = None, friction_feedforward: bool = True,
    ) -> tuple[int, int, Any]:
        """``(address, memory, keep)`` for the simulation loop (:func:`flexjoint.simulation.kernel.pack`
        with ``controller_function(address)``): a fresh C
        controller (``fj_init``, ``fj_observer_init``) whose period ``k`` sets the reference from row
        ``k`` of ``q_d`` (``(N, n)`` [rad]) or of ``states`` (``(N, 6n)``: ``q_d, theta_d, dtheta_d,
        ddtheta_d, tau_d, dtau_d``) and computes the command, with the observer when ``observer``.
        ``keep`` holds the memory the function reads: keep it alive while the loop runs.

        Parameters
        ----------
        q_d
            Desired link positions [rad], one control period per row, shape ``(N, n)``; ``None`` (and no
            ``states``) keeps the reference of ``fj_init``, ``q_d = 0``.
        states
            Reference states per control period, shape ``(N, 6n)``: ``q_d, theta_d, dtheta_d, ddtheta_d,
            tau_d, dtau_d`` (link coordinates, [rad], [rad/s], [rad/s^2], [N m], [N m/s]); when given, it is
            used instead of ``q_d``.
        observer
            Run the friction observer (``fj_observer_command``) instead of ``fj_motor_command``.
        derivatives
            The reference and its first three derivatives per control period, shape ``(N, 4n)`` (link
            coordinates [rad], [rad/s], [rad/s^2], [rad/s^3]): the C feed-forward computes the reference state
            (``fj_feedforward_start`` in period 0, then ``fj_feedforward_step`` every period); used instead of
            ``states`` and ``q_d``. Only for a folder exported with the feed-forward.
        friction_feedforward
            With ``derivatives``: add the friction feed-forward (the struct's ``friction``).
        """
        n = self.n
        if derivatives is not None:
            self._feedforward("fj_feedforward_step")
        refs: list[FloatArray] = []
        ptrs: list[int | None] = [None, None, None]
        for slot, (arr, width) in enumerate(((q_d, n), (states, 6 * n), (derivatives, 4 * n))):
            if arr is not None:
                a = np.ascontiguousarray(arr, dtype=np.float64)
                if a.ndim != 2 or a.shape[1] != width:
                    raise ValidationError(("q_d", "states", "derivatives")[slot], f"shape (N, {width})",
                                          f"shape {a.shape}")  # fmt: skip
                refs.append(a)
                ptrs[slot] = a.ctypes.data
        mem = np.zeros(-(-int(self._lib.fj_sil_size()) // 8))
        self._lib.fj_sil_start(mem.ctypes.data, ptrs[0], ptrs[1], ptrs[2], int(bool(observer)),
                               int(bool(friction_feedforward)))
        address = ctypes.cast(self._lib.fj_sil_period, ctypes.c_void_p).value
        return int(address or 0), int(mem.ctypes.data), (mem, refs, self)
