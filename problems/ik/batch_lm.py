"""The default IK solver: a multi-start Levenberg-Marquardt vectorised over a batch of starts.

``batch`` random starts advance together, one array operation per step for all of them, so
the Python-level cost of an iteration (about 40 numpy calls, each ~1 us whatever its size) is
paid once for the batch, not once per start. The first batch is the best ``batch`` of
``screen`` uniform samples. A start that converges ends the solve (or, for all solutions, is
recorded and replaced); a start that stalls (damping beyond ``mu_max``: a local minimum or a
joint limit) or runs ``max_iter`` iterations is replaced by a fresh uniform start, until
``max_starts`` starts have been spent.

This is the specialised hot path (numpy's per-call cost, not arithmetic, sets its speed):
kinematics are computed inline from the arm's link-matrix basis into preallocated arrays, the pose
errors of all starts come out of one matrix product, and the weighted Jacobian out of
another. The general, evaluator-based path is the ``lm`` algorithm on an
:class:`~optframe.problems.ik.objective.IKProblem`.

Residual and step (Wampler 1986; Sugihara 2011)
    ``e = [P_d - P_h; sqrt(w) log(R_d R_h^T)]`` (6) with the matching rows of the geometric
    Jacobian ``J``; the step solves ``(J^T J + mu I) dq = J^T e``. ``|log(R_d R_h^T)|`` is the
    angle of ``R_d^T R_h``, so the convergence test reads the true errors. The damping
    follows Sugihara: ``mu = lam (E + mu_floor)`` with ``E = e.e``, so the step tends to
    Gauss-Newton (quadratic convergence) as E goes to 0; ``lam`` shrinks after an accepted
    step and grows after a rejected one. New points are projected onto the joint limits, or
    wrapped to ``[-pi, pi)`` for released revolute joints.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .arm import TWO_PI, Arm

try:  # the gufunc behind np.linalg.solve, without its per-call Python checks (~5 us)
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:  # pragma: no cover - other numpy layouts
    def _solve1(H: np.ndarray, g: np.ndarray) -> np.ndarray:
        return np.linalg.solve(H, g[..., None])[..., 0]


@dataclass
class BatchOutcome:
    """What a batch solve found. ``solutions`` are the converged configurations (the first
    one, or all recorded ones); ``best_q`` is the lowest-error point seen (the closest pose
    when nothing converged)."""

    solutions: list[np.ndarray] = field(default_factory=list)
    errors: list[tuple[float, float]] = field(default_factory=list)  # (position m, angle rad) per solution
    best_q: np.ndarray | None = None
    best_E: float = math.inf
    starts: int = 0
    iterations: int = 0
    evaluations: int = 0
    timed_out: bool = False


def _cross_map(sw: float) -> np.ndarray:
    """E (12, 6) with ``(z outer [r, 1]).E = [z x r, sqrt(w) z]`` for the flattened outer product."""
    E = np.zeros((3, 4, 6))
    for a, b, c, sign in ((1, 2, 0, 1), (2, 1, 0, -1), (2, 0, 1, 1), (0, 2, 1, -1), (0, 1, 2, 1), (1, 0, 2, -1)):
        E[a, b, c] = sign
    for a in range(3):
        E[a, 3, 3 + a] = sw
    return E.reshape(12, 6)


def pose_map(Rd: np.ndarray, tool_map: np.ndarray | None = None) -> np.ndarray:
    """G (16, 7) with ``vec(F_n) . G = [p, l, tr - 1]`` for the last DH frame ``F_n`` (row-major).

    ``p`` is the tool position, ``l = vee(R_d R^T - R R_d^T) = sum_j h_j x d_j`` and
    ``tr = tr(R_d^T R) = sum_j d_j . h_j``, all linear in the entries of ``T = F_n tool`` (the
    constant through ``T[3, 3] = 1``), which are linear in those of ``F_n``; so one product
    gives every start's pose error.
    """
    G = np.zeros((4, 4, 7))  # over the entries T[i, j] of the tool pose
    G[0, 3, 0] = G[1, 3, 1] = G[2, 3, 2] = 1.0
    G[3, 3, 6] = -1.0  # T[3, 3] = 1: the constant of tr - 1
    G[1, :3, 3], G[2, :3, 3] = Rd[2], -Rd[1]   # l_x = sum_j R[1, j] Rd[2, j] - R[2, j] Rd[1, j]
    G[2, :3, 4], G[0, :3, 4] = Rd[0], -Rd[2]
    G[0, :3, 5], G[1, :3, 5] = Rd[1], -Rd[0]
    G[:3, :3, 6] = Rd
    G = G.reshape(16, 7)
    # T[i, j] = sum_m F[i, m] tool[m, j]: the tool folds in as kron(I4, tool) (row-major order).
    return G if tool_map is None else tool_map @ G


class BatchLM:
    """Vectorised multi-start damped least squares for one arm (see the module docstring).

    Parameters
    ----------
    arm : Arm
    batch : int
        Starts advanced together.
    screen : int
        Uniform samples from which the first batch is picked (the ``batch`` lowest errors);
        0 or <= batch: the first batch is uniform.
    max_iter : int
        Iterations allowed to one start before it is replaced.
    w_rot : float
        Weight of the squared orientation residual (rad^2 against m^2); 0 solves for the
        position only (with ``tol_rot = inf`` in :meth:`solve`).
    release_limits : bool
        Revolute joints wrap on ``[-pi, pi)`` instead of being clipped to their limits.
    lam0, lam_down, lam_up, mu_floor, mu_max : float
        Damping: initial factor, factor after an accepted / rejected step, floor added to E,
        and the damping beyond which a start counts as stalled.
    """

    def __init__(self, arm: Arm, *, batch: int = 8, screen: int = 0, max_iter: int = 20, w_rot: float = 0.2,
                 release_limits: bool = False, lam0: float = 0.05, lam_down: float = 0.25, lam_up: float = 8.0,
                 mu_floor: float = 1e-6, mu_max: float = 1e4):
        if batch < 1 or max_iter < 1:
            raise ValueError("batch and max_iter must be positive")
        if not (w_rot >= 0 and math.isfinite(w_rot)):  # 0: position only
            raise ValueError(f"w_rot must be a finite non-negative weight, got {w_rot!r}")
        self.arm = arm
        self.n = n = arm.n
        self.batch, self.screen, self.max_iter = int(batch), int(screen), int(max_iter)
        self.w_rot, self.release = float(w_rot), bool(release_limits)
        self.lam0, self.lam_down, self.lam_up = lam0, lam_down, lam_up
        self.mu_floor, self.mu_max = mu_floor, mu_max
        self.lower, self.upper = arm.lower.copy(), arm.upper.copy()
        # Released revolute joints and unlimited ones (URDF continuous joints) wrap on [-pi, pi).
        self.periodic = arm.revolute & (self.release | (np.isneginf(arm.lower) & np.isposinf(arm.upper)))
        self.lower[self.periodic], self.upper[self.periodic] = -math.pi, math.pi
        self._any_clip = bool((~self.periodic & (np.isfinite(self.lower) | np.isfinite(self.upper))).any())
        self._any_periodic = bool(self.periodic.any())
        lo, hi = (arm.released() if self.release else arm).sample_box()
        pri = arm.prismatic
        lo[pri], hi[pri] = np.maximum(lo[pri], self.lower[pri]), np.minimum(hi[pri], self.upper[pri])
        self._sample_lo, self._sample_span = lo, hi - lo
        self._sw = math.sqrt(self.w_rot)
        self._prismatic = bool(pri.any())
        self._offsets = bool(np.any(arm._theta0 != 0))
        parts = [arm._Mc, arm._Ms, arm._M1] + ([arm._Md] if self._prismatic else [])
        self._basis = np.concatenate(parts, axis=1).reshape(n, len(parts), 16)
        self._Ecross = _cross_map(self._sw)
        self._tool_map = np.kron(np.eye(4), arm._end_T) if arm._has_end else None
        self._z_axes = arm._z_axes
        self._u = arm._axes[:, None, :, None]  # (n, 1, 3, 1): joint axes in their frames
        self._diag = slice(None, None, n + 1)
        self._buffers: dict[int, tuple[np.ndarray, ...]] = {}
        self._resize(self.batch)

    def _resize(self, k: int) -> None:
        """Switch to the preallocated arrays for ``k`` configurations (made once per size)."""
        if k not in self._buffers:
            arm, n = self.arm, self.n
            F = np.empty((n + 1, k, 4, 4))
            F[0] = arm._W0  # frame 0 never changes
            # Axis frames as views: W_0..W_{n-1} (motion first, standard DH) or W_1..W_n.
            Fa = F[:-1] if arm.motion_first else F[1:]
            C = np.ones((n, k, self._basis.shape[1]))  # [cos, sin, 1, (dist)]: column 2 stays 1
            # The axes: the frames' z columns (views) when every u_i is z, else R_a u_i (a buffer).
            Z = Fa[:, :, :3, 2, None] if self._z_axes else np.empty((n, k, 3, 1))
            self._buffers[k] = (F, Z, Fa[:, :, :3, 3], F[-1].reshape(k, 16), C,
                                np.empty((n, k, 16)), np.ones((n, k, 4)), Fa[:, :, :3, :3])  # [p - p_i, 1]
        self._k = k
        self._F, self._Z, self._O, self._Fn, self._C, self._A, self._rt, self._Ra = self._buffers[k]

    def _frames(self, Q: np.ndarray) -> None:
        """FK: the joint frames at ``Q`` into the preallocated ``self._F (n + 1, k, 4, 4)``, of
        which ``self._Fn`` (the last frame) and ``self._Z`` (the joint axes) are views."""
        arm, n, k = self.arm, self.n, Q.shape[0]
        if k != self._k:
            self._resize(k)
        QT, C = Q.T, self._C
        if self._prismatic:
            theta = QT * arm.revolute[:, None] + arm._theta0
            np.add(QT * arm.prismatic[:, None], arm._d0, out=C[..., 3])
        else:
            theta = QT + arm._theta0 if self._offsets else QT
        np.cos(theta, out=C[..., 0])
        np.sin(theta, out=C[..., 1])
        A = np.matmul(C, self._basis, out=self._A).reshape(n, k, 4, 4)
        F = self._F
        for i in range(n):  # the chain product: a loop over the joints only
            np.matmul(F[i], A[i], out=F[i + 1])
        if not self._z_axes:
            np.matmul(self._Ra, self._u, out=self._Z)

    # ----------------------------------------------------------------- one evaluation
    def _evaluate(self, Q: np.ndarray, G: np.ndarray, Pd: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Residuals ``e (k, 6)``, ``E = e.e``, angles (rad) and ``J^T`` ``(k, n, 6)`` at ``Q``."""
        self._frames(Q)
        arm, n, k = self.arm, self.n, Q.shape[0]
        out = self._Fn @ G                                   # (k, 7): p, l, tr - 1
        p = out[:, :3]
        rt = self._rt
        np.subtract(p, self._O, out=rt[..., :3])
        JT = ((self._Z * rt[..., None, :]).reshape(n, k, 12) @ self._Ecross).transpose(1, 0, 2)
        if self._prismatic:
            JT[:, arm.prismatic, :3] = self._Z[arm.prismatic, :, :, 0].transpose(1, 0, 2)
            JT[:, arm.prismatic, 3:] = 0.0
        np.subtract(Pd, p, out=p)                            # out[:, :3] becomes P_d - P_h
        l = out[:, 3:6]
        ln = np.sqrt(np.einsum("ki,ki->k", l, l))           # 2 sin(phi)
        angle = np.arctan2(ln, out[:, 6])
        if ln.min() < 1e-12:
            scale = _degenerate_scale(out, ln, angle)
        else:
            scale = angle / ln
        if self._sw != 1.0:
            scale *= self._sw
        np.multiply(l, scale[:, None], out=l)               # out[:, 3:6] becomes sqrt(w) log(R_d R^T)
        e = out[:, :6]
        return e, np.einsum("ki,ki->k", e, e), angle, JT

    def _project(self, Q: np.ndarray) -> np.ndarray:
        if self._any_clip:
            Q = np.minimum(np.maximum(Q, self.lower, out=Q), self.upper, out=Q)
        if self._any_periodic:
            Q[:, self.periodic] = np.mod(Q[:, self.periodic] + math.pi, TWO_PI) - math.pi
        return Q

    @property
    def sample_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, span)`` of the box random starts are drawn from."""
        return self._sample_lo.copy(), self._sample_span.copy()

    def _random(self, rng: np.random.Generator, k: int) -> np.ndarray:
        return self._sample_lo + rng.random((k, self.n)) * self._sample_span

    def _first_batch(self, rng: np.random.Generator, G: np.ndarray, Pd: np.ndarray) -> np.ndarray:
        """The first starts: uniform, or the best ``batch`` of ``screen`` uniform samples."""
        if self.screen <= self.batch:
            return self._random(rng, self.batch)
        S = self._random(rng, self.screen)
        return S[np.argpartition(self._screen_error(S, G, Pd), self.batch - 1)[: self.batch]]

    def _screen_error(self, Q: np.ndarray, G: np.ndarray, Pd: np.ndarray) -> np.ndarray:
        """A ranking error without the Jacobian: ``|P_d - P_h|^2 + 2 w (2 - (tr - 1))``, the
        orientation part ``4 w (1 - cos phi)``, increasing with the angle like ``w phi^2``."""
        self._frames(Q)
        out = self._Fn @ G
        d = out[:, :3] - Pd
        return np.einsum("ki,ki->k", d, d) - (2.0 * self.w_rot) * out[:, 6]

    # ----------------------------------------------------------------- solve
    def solve(
        self,
        Td: np.ndarray,
        rng: np.random.Generator,
        *,
        tol_pos: float = 1e-6,
        tol_rot: float = 1e-6,
        max_starts: int = 200,
        all_solutions: bool = False,
        polish_pos: float | None = None,
        polish_rot: float | None = None,
        max_time: float | None = None,
        x0: np.ndarray | None = None,
        on_solution: Callable[[np.ndarray], bool] | None = None,
    ) -> BatchOutcome:
        """Solve for the pose ``Td`` (4x4).

        Without ``all_solutions`` the first start whose errors are within ``tol_pos`` /
        ``tol_rot`` ends the solve. With it, converged starts are recorded (once driven below
        ``polish_pos`` / ``polish_rot`` when given, or as soon as they stall within the
        tolerances) and replaced, until ``max_starts`` starts have been used or
        ``on_solution`` (called with each recorded solution) returns True. ``x0``, when
        given, is the first start.
        """
        Td = np.asarray(Td, dtype=float)
        tight = (tol_pos if polish_pos is None else min(tol_pos, polish_pos),
                 tol_rot if polish_rot is None else min(tol_rot, polish_rot))
        deadline = math.inf if max_time is None else time.perf_counter() + max_time
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return self._solve(Td, rng, (tol_pos, tol_rot), tight, max_starts, all_solutions, deadline, x0, on_solution)

    def _solve(self, Td, rng, tol, tight, max_starts, all_solutions, deadline, x0, on_solution) -> BatchOutcome:
        B, n, w = self.batch, self.n, self.w_rot
        Pd = Td[:3, 3].copy()
        G = pose_map(Td[:3, :3], self._tool_map)
        lam_down, lam_up, floor, mu_max = self.lam_down, self.lam_up, self.mu_floor, self.mu_max
        # Within tolerance implies E <= tol_pos^2 + w tol_rot^2: a cheap test gates the exact one.
        E_gate = tol[0] ** 2 + (w * tol[1] ** 2 if w > 0 else 0.0)  # (w = 0: position only, tol_rot may be inf)
        out = BatchOutcome(starts=B)
        Qt = self._first_batch(rng, G, Pd)
        if x0 is not None:
            x0 = np.array(x0, dtype=float).reshape(-1)
            if x0.shape != (n,) or not np.isfinite(x0).all():
                raise ValueError(f"x0 must be {n} finite joint values, got {x0.tolist()}")
            Qt[0] = self._project(x0[None, :])[0]
        Q, E = Qt, np.full(B, math.inf)
        lam = np.full(B, self.lam0)
        expiry = np.full(B, self.max_iter)  # iteration at which each row's start is replaced
        next_expiry = self.max_iter
        alive = np.ones(B, dtype=bool)      # rows that still own a start (the budget may run out)
        e = rot = JT = None
        it = 0
        while True:
            et, Et, rott, JTt = self._evaluate(Qt, G, Pd)
            it += 1
            acc = Et < E
            if e is None or acc.all():
                Q, E, e, rot, JT = Qt, Et, et, rott, JTt
                lam *= lam_down
                stalled = None
            else:
                np.copyto(Q, Qt, where=acc[:, None])
                np.copyto(E, Et, where=acc)
                np.copyto(e, et, where=acc[:, None])
                np.copyto(rot, rott, where=acc)
                np.copyto(JT, JTt, where=acc[:, None, None])
                lam = np.where(acc, lam * lam_down, lam * lam_up)
                stalled = True
            if E.min() <= E_gate:
                pos = np.sqrt(np.einsum("ki,ki->k", e[:, :3], e[:, :3]))
                ok = (pos <= tol[0]) & (rot <= tol[1]) & alive
                if not all_solutions and ok.any():
                    i = int(np.argmax(ok))
                    out.solutions.append(Q[i].copy())
                    out.errors.append((float(pos[i]), float(rot[i])))
                    return self._finish(out, it, Q, E)
            else:
                ok = None
            mu = lam * (E + floor)
            if stalled is not None or it >= next_expiry or (all_solutions and ok is not None):
                stalled = ((mu > mu_max) | (expiry <= it)) & alive
                if all_solutions and ok is not None:
                    done = ok & (((pos <= tight[0]) & (rot <= tight[1])) | stalled)
                    for i in np.flatnonzero(done):
                        out.solutions.append(Q[i].copy())
                        out.errors.append((float(pos[i]), float(rot[i])))
                        if on_solution is not None and on_solution(Q[i]):
                            return self._finish(out, it, Q, E)
                    stalled |= done
            if time.perf_counter() > deadline:
                out.timed_out = True
                return self._finish(out, it, Q, E)
            # The step, for every start at once: (J^T J + mu I) dq = J^T e (weights in J and e).
            H = JT @ JT.transpose(0, 2, 1)
            H.reshape(B, n * n)[:, self._diag] += mu[:, None]
            dq = _solve1(H, (JT @ e[:, :, None])[:, :, 0])
            Qt = self._project(Q + dq)
            if stalled is not None and stalled.any():
                idx = np.flatnonzero(stalled)
                self._note_best(out, Q, E, idx)
                room = max(0, max_starts - out.starts)
                fresh, dead = idx[:room], idx[room:]
                if dead.size:
                    alive[dead] = False
                    expiry[dead] = np.iinfo(expiry.dtype).max
                    if not alive.any():
                        return self._finish(out, it, Q, E)
                if fresh.size:
                    Qt[fresh] = self._random(rng, fresh.size)
                    E[fresh], lam[fresh], expiry[fresh] = math.inf, self.lam0, it + self.max_iter
                    out.starts += fresh.size
                next_expiry = int(expiry.min())

    @staticmethod
    def _note_best(out: BatchOutcome, Q: np.ndarray, E: np.ndarray, idx: np.ndarray) -> None:
        i = idx[int(np.argmin(E[idx]))]
        if E[i] < out.best_E:
            out.best_E, out.best_q = float(E[i]), Q[i].copy()

    def _finish(self, out: BatchOutcome, it: int, Q: np.ndarray, E: np.ndarray) -> BatchOutcome:
        out.iterations = it
        out.evaluations = it * self.batch + (self.screen if self.screen > self.batch else 0)
        self._note_best(out, Q, E, np.arange(len(E)))
        return out


def _degenerate_scale(out: np.ndarray, ln: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation-vector scale where ``|l| = 2 sin(phi)`` vanishes: ``l / 2`` near phi = 0. Near
    phi = pi ``l`` carries no axis; the scale ``pi / 1e-12`` keeps the step finite and its
    direction arbitrary (a rejected step then grows the damping)."""
    near_zero = out[:, 6] > -1.0  # tr > 0
    safe = np.where(ln < 1e-12, 1.0, ln)
    return np.where(ln < 1e-12, np.where(near_zero, 0.5, math.pi / 1e-12), angle / safe)
