"""Shared test helpers: problems with known optima whose calls are counted independently of
the evaluator, by wrapping the user's function."""

from __future__ import annotations

import numpy as np

import optframe


class Recorder:
    """Wraps a vectorised objective (and gradient) and records every point it is given."""

    def __init__(self, f, g=None):
        self.f, self.g = f, g
        self.points: list[np.ndarray] = []
        self.grad_calls = 0

    def fun(self, X):
        X = np.atleast_2d(X)
        self.points.append(X.copy())
        return self.f(X)

    def jac(self, X):
        self.grad_calls += np.atleast_2d(X).shape[0]
        return self.g(X)

    @property
    def nfev(self) -> int:
        return int(sum(len(p) for p in self.points))

    @property
    def all_points(self) -> np.ndarray:
        return np.concatenate(self.points) if self.points else np.empty((0, 0))


SHIFT = np.array([0.3, -0.2, 0.1])


def shifted_sphere(X):
    return ((X - SHIFT) ** 2).sum(axis=1)


def shifted_sphere_grad(X):
    return 2 * (X - SHIFT)


def make_sphere(with_gradient: bool = True) -> tuple[optframe.Problem, Recorder]:
    rec = Recorder(shifted_sphere, shifted_sphere_grad)
    problem = optframe.FunctionProblem(
        rec.fun, [(-1.0, 1.0)] * 3, jac=rec.jac if with_gradient else None, vectorized=True,
        name="shifted_sphere", f_star=0.0, x_star=SHIFT,
    )
    return problem, rec


def random_serial_chain(seed: int = 7, n: int = 5):
    """A general serial chain with nothing special about it: random fixed transforms, random unit
    axes, revolute and prismatic joints, offsets and limits (no base or tool)."""
    from optframe.problems.ik import SerialChain

    rng = np.random.default_rng(seed)
    fixed = np.array([np.eye(4)] * (n + 1))
    for T in fixed:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        T[:3, :3] = q * np.sign(np.linalg.det(q))
        T[:3, 3] = rng.normal(size=3)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    revolute = [True, False, True, True, False][:n]
    return SerialChain(fixed=fixed, axis=axis, revolute=revolute, offset=rng.normal(size=n),
                       lower=-np.ones(n), upper=np.ones(n))


def random_mixed_chain(seed: int, n: int = 5):
    """A random serial chain of ``n`` joints, each revolute with probability 0.7 (else prismatic),
    random unit axes, fixed transforms and offsets, limits +-1.5: a family for success rates."""
    from optframe.problems.ik import SerialChain

    rng = np.random.default_rng(seed)
    fixed = np.array([np.eye(4)] * (n + 1))
    for T in fixed:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        T[:3, :3] = q * np.sign(np.linalg.det(q))
        T[:3, 3] = rng.normal(size=3)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    return SerialChain(fixed=fixed, axis=axis, revolute=list(rng.random(n) < 0.7), offset=rng.normal(size=n),
                       lower=np.full(n, -1.5), upper=np.full(n, 1.5))
