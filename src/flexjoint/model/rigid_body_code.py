"""The URDF's rigid-body terms as compiled code, for the simulation loop.

:class:`CompiledRigidBody` generates C for ``M(q)``, ``h(q, dq) = C(q, dq) dq + g(q)`` and
``G(q) = dg/dq`` of a URDF model from its :class:`~flexjoint.model.symbolic.URDFSpec`:
adam-robotics builds them symbolically from the URDF (the locked joints fixed in place, the
model's gravity vector), CasADi differentiates ``g`` and writes the named functions
:data:`TERMS_FUNCTION` and :data:`GRAVITY_FUNCTION` as straight-line C (its whole file, nothing
cut out), and the system C compiler builds a shared library (:func:`flexjoint._ccode.load_library`).
No rigid-body algorithm is written here; Pinocchio stays the reference the tests compare against
(and every build is checked against the rigid body it was made for).

The function ``int fj_rb_terms(const double *q, const double *dq, double *M, double *h,
double *G, double *g)`` writes ``M`` and ``G`` row-major ``(n, n)``, ``h`` and ``g`` ``(n,)``; the
simulation loop calls it through its address (``g`` apart lets it scale inertia and gravity
separately: :meth:`CompiledRigidBody.scaled`, the perturbed plants of a robustness study).
``fj_rb_stage``, of the same signature, writes ``M``, ``h`` and ``g`` only and leaves ``G`` as it
is: the terms an integrator stage needs (the ``exact`` mode calls it at every Runge-Kutta stage,
where ``dg/dq`` would be 40 % of the work for nothing: about 1500 of 2500 operations on
``medical-7dof``).
``fj_rb_gravity_batch`` gives ``g`` for many configurations in one call (the controller's
offsets along a reference). Both call CasADi's functions by their names; they are the library's
only visible symbols. Libraries are cached in ``$FLEXJOINT_CACHE`` (default
``~/.cache/flexjoint``), keyed by a hash of the URDF's bytes, the joints, the locked joints,
gravity, the generator's version, adam-robotics' and CasADi's, and the flags: built once per robot.
"""

from __future__ import annotations

import copy
import ctypes
import json
from typing import Any

import numpy as np

from .._ccode import cache_directory, compiler, load_library
from .._checks import FloatArray
from ..errors import ValidationError
from .rigid import RigidBody
from .symbolic import URDFSpec, adam_model, casadi_c, generator_versions

__all__ = ["GRAVITY_FUNCTION", "STAGE_FUNCTION", "TERMS_FUNCTION", "CompiledRigidBody", "cache_directory", "compiler",
           "isa_flags"]  # fmt: skip

_GENERATOR_VERSION = "5"
#: The flags of the build: C99, optimised, CasADi's functions hidden (only the entry points visible); the host's
#: vector instructions are added where it has them (:func:`isa_flags`).
CFLAGS = ("-std=c99", "-O2", "-fvisibility=hidden")
#: The names of CasADi's functions: ``(q, dq) -> (M, h, dg/dq, g)`` and ``q -> g``.
TERMS_FUNCTION, GRAVITY_FUNCTION = "fj_rb_terms_casadi", "fj_rb_gravity_casadi"
#: CasADi's ``(q, dq) -> (M, h, g)``: an integrator stage's terms (no ``dg/dq``).
STAGE_FUNCTION = "fj_rb_stage_casadi"


def isa_flags() -> tuple[str, ...]:
    """``("-mavx2", "-mfma")`` on a host with both (x86-64 since 2013), else nothing.

    ISO C (``-std=c99``) does not contract ``a * b + c`` into one fused operation, so the code computes the same
    numbers to the last bit with these flags as without them (a test compares the two builds), only faster:
    measured on ``medical-7dof``, the terms take 480 instead of 645 ns a call. The flags are part of the cache key,
    so a machine without the instructions never loads a library built with them."""
    import llvmlite.binding as llvm  # numba's: what it compiles the loop for

    features = llvm.get_host_cpu_features()
    return ("-mavx2", "-mfma") if features.get("avx2") and features.get("fma") else ()


def _call(fun: Any, name: str, inputs: list[str], outputs: list[str]) -> str:
    """C statements that call CasADi's function ``name`` (``fun``) with ``inputs`` and ``outputs`` and
    work arrays of the sizes it asks for, and return what it returns."""
    sizes = {"arg": int(fun.sz_arg()), "res": int(fun.sz_res()), "iw": int(fun.sz_iw()), "w": int(fun.sz_w())}
    lines = [
        f"    const casadi_real *arg[{max(sizes['arg'], 1)}];",
        f"    casadi_real *res[{max(sizes['res'], 1)}];",
        f"    casadi_int iw[{max(sizes['iw'], 1)}];",
        f"    casadi_real w[{max(sizes['w'], 1)}];",
        *(f"    arg[{i}] = {v};" for i, v in enumerate(inputs)),
        *(f"    res[{i}] = {v};" for i, v in enumerate(outputs)),
        f"    return {name}(arg, res, iw, w, 0);",
    ]
    return "\n".join(lines) + "\n"


def _source(spec: URDFSpec) -> str:
    import casadi as cs

    kd = adam_model(spec)
    n = spec.n
    q, dq = cs.SX.sym("q", n), cs.SX.sym("dq", n)
    H = np.eye(4)
    try:
        M = kd.mass_matrix(H, q)[6:, 6:]
        h = kd.bias_force(H, q, np.zeros(6), dq)[6:]
        g = kd.gravity_term(H, q)[6:]
    except (ValueError, RuntimeError) as exc:  # adam-robotics 0.5 cannot build prismatic joints (CasADi asserts)
        raise ValidationError("robot.rigid_body", "a URDF adam-robotics can build (revolute joints)",
                              f"{spec.urdf.name} (adam-robotics: {exc})") from None  # fmt: skip
    # CasADi writes dense matrices column-major: M and G are symmetric, so row-major is the same
    f = cs.Function(TERMS_FUNCTION, [q, dq], [cs.densify(M), cs.densify(h), cs.densify(cs.jacobian(g, q)),
                                              cs.densify(g)], {"cse": True})  # fmt: skip
    fs = cs.Function(STAGE_FUNCTION, [q, dq], [cs.densify(M), cs.densify(h), cs.densify(g)], {"cse": True})
    fg = cs.Function(GRAVITY_FUNCTION, [q], [cs.densify(g)], {"cse": True})
    visible = '__attribute__((visibility("default")))'
    signature = "(const double *q, const double *dq, double *M, double *h, double *G, double *g)"
    return (
        f"{casadi_c('fj_rb', [f, fs, fg])}\n"
        f"/* the library's entry points: CasADi's functions called by their names */\n"
        f"{visible} int fj_rb_terms{signature}\n"
        f"{{\n{_call(f, TERMS_FUNCTION, ['q', 'dq'], ['M', 'h', 'G', 'g'])}}}\n\n"
        "/* M, h and g of an integrator stage; G is left as it is */\n"
        f"{visible} int fj_rb_stage{signature}\n"
        f"{{\n    (void)G;\n{_call(fs, STAGE_FUNCTION, ['q', 'dq'], ['M', 'h', 'g'])}}}\n\n"
        "static int fj_rb_gravity(const double *q, double *g)\n"
        f"{{\n{_call(fg, GRAVITY_FUNCTION, ['q'], ['g'])}}}\n\n"
        "/* g(q) for rows of q, (rows, n) row-major each */\n"
        f"{visible} int fj_rb_gravity_batch(const double *q, long long rows, double *g)\n{{\n"
        "    long long k;\n"
        f"    for (k = 0; k < rows; ++k) {{\n        fj_rb_gravity(q + k * {n}, g + k * {n});\n    }}\n"
        "    return 0;\n}\n"
    )


def _key(spec: URDFSpec) -> bytes:
    return spec.key() + json.dumps([_GENERATOR_VERSION, *generator_versions()]).encode()


class CompiledRigidBody:
    """The compiled rigid-body terms of a URDF model (module doc), built or taken from the cache.

    Parameters
    ----------
    spec
        What the code is generated from (:meth:`~flexjoint.model.pinocchio_model.PinocchioModel.urdf_spec`).
    reference
        The rigid body ``spec`` describes: every build is checked against its terms, and it is
        kept (:attr:`rigid_body`) for the check in another process.

    Raises
    ------
    CompilerError
        Without a C compiler, or when the generated code does not compile.
    ValidationError
        When the generated terms differ from the reference's (1e-9 relative, at seeded configurations).
    """

    def __init__(self, spec: URDFSpec, reference: RigidBody) -> None:
        self.spec = spec
        self.rigid_body = reference
        self.n = spec.n
        self.library, lib = load_library(
            "rigid-body", lambda: {"fj_rb.c": _source(spec)}, flags=(*CFLAGS, *isa_flags()), key=_key(spec),
            failure=f"the rigid body of {spec.urdf.name} does not compile",
        )  # fmt: skip
        self._fn, self._stage = lib.fj_rb_terms, lib.fj_rb_stage
        for fn in (self._fn, self._stage):
            fn.argtypes = [ctypes.c_void_p] * 6
            fn.restype = ctypes.c_int
        self._batch = lib.fj_rb_gravity_batch
        self._batch.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p]
        self._batch.restype = ctypes.c_int
        self._lib = lib
        self.address = int(ctypes.cast(self._fn, ctypes.c_void_p).value or 0)
        #: the address of ``fj_rb_stage`` (``M``, ``h``, ``g`` only), for the loop's integrator stages
        self.stage_address = int(ctypes.cast(self._stage, ctypes.c_void_p).value or 0)
        #: ``f_M``, ``f_g``: the loop uses ``f_M M``, ``f_M C dq + f_g g`` and ``f_g dg/dq`` (:meth:`scaled`)
        self.inertia_scale, self.gravity_scale = 1.0, 1.0
        self._check()

    def scaled(self, inertia: float, gravity: float) -> CompiledRigidBody:
        """The same code for ``f_M M``, ``f_M C dq + f_g g``, ``f_g dg/dq`` (on top of this one's factors): the
        plant of :class:`~flexjoint.model.uncertainty.ScaledRigidBody`, without building anything."""
        out = copy.copy(self)
        out.inertia_scale, out.gravity_scale = self.inertia_scale * float(inertia), self.gravity_scale * float(gravity)
        return out

    def terms(self, q: object, dq: object, stage: bool = False) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(M, h, G)`` at ``(q, dq)`` from the compiled code, with this object's factors (for checks); with
        ``stage``, from ``fj_rb_stage`` (``G`` then zero: the function does not write it)."""
        n = self.n
        qa, va = (np.ascontiguousarray(v, dtype=np.float64) for v in (q, dq))
        M, h, G, g = np.empty((n, n)), np.empty(n), np.zeros((n, n)), np.empty(n)
        fn = self._stage if stage else self._fn
        fn(qa.ctypes.data, va.ctypes.data, M.ctypes.data, h.ctypes.data, G.ctypes.data, g.ctypes.data)
        f_M, f_g = self.inertia_scale, self.gravity_scale
        return f_M * M, f_M * h + (f_g - f_M) * g, f_g * G

    def gravity_batch(self, q: object) -> FloatArray:
        """``g(q)`` [N m] row by row, ``q`` of shape ``(N, n)``, from the compiled code (one call)."""
        qa = np.ascontiguousarray(q, dtype=np.float64)
        if qa.ndim != 2 or qa.shape[1] != self.n:
            raise ValidationError("q", f"shape (N, {self.n})", f"shape {qa.shape}")
        g = np.empty_like(qa)
        self._batch(qa.ctypes.data, qa.shape[0], g.ctypes.data)
        if self.gravity_scale != 1.0:
            g *= self.gravity_scale
        return g

    def _check(self) -> None:
        rb = self.rigid_body
        lo, hi = rb.joint_ranges()
        rng = np.random.default_rng(0)
        for _ in range(4):
            q, dq = rng.uniform(lo, hi), rng.uniform(-1.0, 1.0, self.n)
            M, h, G = self.terms(q, dq)
            M_s, h_s, _ = self.terms(q, dq, stage=True)
            for name, got, want in (("M", M, rb.mass_matrix(q)), ("h", h, rb.nonlinear_effects(q, dq) + rb.gravity(q)),
                                    ("dg/dq", G, rb.gravity_jacobian(q)), ("stage M", M_s, M), ("stage h", h_s, h),
                                    ("g", self.gravity_batch(q[None])[0], rb.gravity(q))):  # fmt: skip
                scale = max(float(np.max(np.abs(want))), 1e-9)
                if not float(np.max(np.abs(got - want))) <= 1e-9 * scale:
                    raise ValidationError("robot.rigid_body", f"compiled {name} equal to Pinocchio's",
                                          f"a difference of {np.max(np.abs(got - want)):.3g}")  # fmt: skip

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (_rebuilt, (self.spec, self.rigid_body, self.inertia_scale, self.gravity_scale))


def _rebuilt(spec: URDFSpec, reference: RigidBody, inertia: float, gravity: float) -> CompiledRigidBody:
    """A :class:`CompiledRigidBody` in another process (from the cache), with its factors."""
    built = CompiledRigidBody(spec, reference)
    return built if inertia == 1.0 and gravity == 1.0 else built.scaled(inertia, gravity)
