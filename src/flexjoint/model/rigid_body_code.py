"""The URDF's rigid-body terms as compiled code, for the simulation loop.

:class:`CompiledRigidBody` generates C for ``M(q)``, ``h(q, dq) = C(q, dq) dq + g(q)`` and
``G(q) = dg/dq`` of a :class:`~flexjoint.model.pinocchio_model.PinocchioModel`: adam-robotics
builds them symbolically from the URDF (the locked joints fixed in place, the model's
gravity vector), CasADi differentiates ``g`` and writes straight-line C, and the system C
compiler builds a shared library. No rigid-body algorithm is written here; Pinocchio stays
the reference the tests compare against (and every build is checked against it).

The function ``int fj_rb_terms(const double *q, const double *dq, double *M, double *h,
double *G, double *g)`` writes ``M`` and ``G`` row-major ``(n, n)``, ``h`` and ``g`` ``(n,)``; the
simulation loop calls it through its address (``g`` apart lets it scale inertia and gravity
separately: :meth:`CompiledRigidBody.scaled`, the perturbed plants of a robustness study).
``fj_rb_gravity_batch`` gives ``g`` for many configurations in one call (the controller's
offsets along a reference). Libraries are cached in ``$FLEXJOINT_CACHE`` (default
``~/.cache/flexjoint``), keyed by a hash of the URDF's bytes, the joints, the locked joints,
gravity and the generator's version: built once per robot.
"""

from __future__ import annotations

import copy
import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._checks import FloatArray
from ..errors import CompilerError, ValidationError
from .gravity_code import _function_body, adam_model

if TYPE_CHECKING:
    from .pinocchio_model import PinocchioModel

__all__ = ["CompiledRigidBody", "cache_directory", "compiler"]

_GENERATOR_VERSION = "3"
_CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` or ``cc`` when on the path, else ``None``."""
    return shutil.which(os.environ.get("CC", "cc"))


def cache_directory() -> Path:
    """Where compiled rigid bodies are kept: ``$FLEXJOINT_CACHE`` or ``~/.cache/flexjoint``."""
    return Path(os.environ.get("FLEXJOINT_CACHE", Path.home() / ".cache" / "flexjoint"))


def _key(rb: PinocchioModel) -> str:
    h = hashlib.sha256(Path(rb.urdf).read_bytes())
    h.update(json.dumps([list(rb.joints), dict(rb.locked), [float(v) for v in rb.model.gravity.linear],
                         _GENERATOR_VERSION]).encode())  # fmt: skip
    return h.hexdigest()[:20]


def _source(rb: PinocchioModel) -> str:
    import casadi as cs

    kd = adam_model(rb)
    n = rb.n
    q, dq = cs.SX.sym("q", n), cs.SX.sym("dq", n)
    H = np.eye(4)
    try:
        M = kd.mass_matrix(H, q)[6:, 6:]
        h = kd.bias_force(H, q, np.zeros(6), dq)[6:]
        g = kd.gravity_term(H, q)[6:]
    except (ValueError, RuntimeError) as exc:  # adam-robotics 0.5 cannot build prismatic joints (CasADi asserts)
        raise ValidationError("robot.rigid_body", "a URDF adam-robotics can build (revolute joints)",
                              f"{Path(rb.urdf).name} (adam-robotics: {exc})") from None  # fmt: skip
    # CasADi writes dense matrices column-major: M and G are symmetric, so row-major is the same
    f = cs.Function("fj_rb_casadi", [q, dq], [cs.densify(M), cs.densify(h), cs.densify(cs.jacobian(g, q)),
                                              cs.densify(g)], {"cse": True})  # fmt: skip
    fg = cs.Function("fj_rb_casadi", [q], [cs.densify(g)], {"cse": True})
    bodies = []
    for fun in (f, fg):
        gen = cs.CodeGenerator("fj_rb", {"with_export": False, "with_header": False, "casadi_real": "double"})
        gen.add(fun)
        bodies.append(_function_body(gen.dump()))
    return (
        "#include <math.h>\n\n"
        "int fj_rb_terms(const double *q, const double *dq, double *M, double *h, double *G, double *g)\n{\n"
        "    const double *arg[2];\n    double *res[4];\n"
        "    arg[0] = q;\n    arg[1] = dq;\n    res[0] = M;\n    res[1] = h;\n    res[2] = G;\n    res[3] = g;\n"
        f"{bodies[0]}    return 0;\n}}\n\n"
        "static void fj_rb_gravity(const double *q, double *g)\n{\n"
        "    const double *arg[1];\n    double *res[1];\n    arg[0] = q;\n    res[0] = g;\n"
        f"{bodies[1]}}}\n\n"
        "/* g(q) for rows of q, (rows, n) row-major each */\n"
        "int fj_rb_gravity_batch(const double *q, long long rows, double *g)\n{\n"
        "    long long k;\n"
        f"    for (k = 0; k < rows; ++k) {{\n        fj_rb_gravity(q + k * {n}, g + k * {n});\n    }}\n"
        "    return 0;\n}\n"
    )


class CompiledRigidBody:
    """The compiled rigid-body terms of a URDF model (module doc), built or taken from the cache.

    Raises
    ------
    CompilerError
        Without a C compiler, or when the generated code does not compile.
    ValidationError
        When the generated terms differ from Pinocchio's (1e-9 relative, at seeded configurations).
    """

    def __init__(self, rigid_body: PinocchioModel) -> None:
        self.rigid_body = rigid_body
        self.n = rigid_body.n
        key = _key(rigid_body)
        self.library = cache_directory() / f"rigid-body-{key}.so"
        if not self.library.is_file():
            self._build(rigid_body)
        lib = ctypes.CDLL(str(self.library))
        self._fn = lib.fj_rb_terms
        self._fn.argtypes = [ctypes.c_void_p] * 6
        self._fn.restype = ctypes.c_int
        self._batch = lib.fj_rb_gravity_batch
        self._batch.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p]
        self._batch.restype = ctypes.c_int
        self._lib = lib
        self.address = int(ctypes.cast(self._fn, ctypes.c_void_p).value or 0)
        #: ``f_M``, ``f_g``: the loop uses ``f_M M``, ``f_M C dq + f_g g`` and ``f_g dg/dq`` (:meth:`scaled`)
        self.inertia_scale, self.gravity_scale = 1.0, 1.0
        self._check()

    def scaled(self, inertia: float, gravity: float) -> CompiledRigidBody:
        """The same code for ``f_M M``, ``f_M C dq + f_g g``, ``f_g dg/dq`` (on top of this one's factors): the
        plant of :class:`~flexjoint.model.uncertainty.ScaledRigidBody`, without building anything."""
        out = copy.copy(self)
        out.inertia_scale, out.gravity_scale = self.inertia_scale * float(inertia), self.gravity_scale * float(gravity)
        return out

    def _build(self, rb: PinocchioModel) -> None:
        cc = compiler()
        if cc is None:
            raise CompilerError(f"no C compiler: {os.environ.get('CC', 'cc')!r} is not on the path (set CC or "
                                "install one)")  # fmt: skip
        self.library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "fj_rb.c"
            src.write_text(_source(rb), encoding="utf-8")
            out = Path(tmp) / self.library.name
            done = subprocess.run([cc, *_CFLAGS, str(src), "-o", str(out), "-lm"], capture_output=True,
                                  encoding="utf-8", errors="replace", check=False)  # fmt: skip
            if done.returncode != 0:
                raise CompilerError(f"the rigid body of {Path(rb.urdf).name} does not compile:\n"
                                    + "\n".join(done.stderr.splitlines()[:8]))  # fmt: skip
            os.replace(out, self.library)  # atomic: parallel builds do not see half a library

    def terms(self, q: object, dq: object) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(M, h, G)`` at ``(q, dq)`` from the compiled code, with this object's factors (for checks)."""
        n = self.n
        qa, va = (np.ascontiguousarray(v, dtype=np.float64) for v in (q, dq))
        M, h, G, g = np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(n)
        self._fn(qa.ctypes.data, va.ctypes.data, M.ctypes.data, h.ctypes.data, G.ctypes.data, g.ctypes.data)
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
            for name, got, want in (("M", M, rb.mass_matrix(q)), ("h", h, rb.nonlinear_effects(q, dq) + rb.gravity(q)),
                                    ("dg/dq", G, rb.gravity_jacobian(q)),
                                    ("g", self.gravity_batch(q[None])[0], rb.gravity(q))):  # fmt: skip
                scale = max(float(np.max(np.abs(want))), 1e-9)
                if not float(np.max(np.abs(got - want))) <= 1e-9 * scale:
                    raise ValidationError("robot.rigid_body", f"compiled {name} equal to Pinocchio's",
                                          f"a difference of {np.max(np.abs(got - want)):.3g}")  # fmt: skip

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (_rebuilt, (self.rigid_body, self.inertia_scale, self.gravity_scale))


def _rebuilt(rigid_body: PinocchioModel, inertia: float, gravity: float) -> CompiledRigidBody:
    """A :class:`CompiledRigidBody` in another process (from the cache), with its factors."""
    built = CompiledRigidBody(rigid_body)
    return built if inertia == 1.0 and gravity == 1.0 else built.scaled(inertia, gravity)
