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
        rec.fun,
        [(-1.0, 1.0)] * 3,
        jac=rec.jac if with_gradient else None,
        vectorized=True,
        name="shifted_sphere",
        f_star=0.0,
        x_star=SHIFT,
    )
    return problem, rec


def _random_frames(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Random fixed transforms (``n + 1`` proper rotations and offsets) and unit joint axes."""
    fixed = np.array([np.eye(4)] * (n + 1))
    for T in fixed:
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        T[:3, :3] = q * np.sign(np.linalg.det(q))
        T[:3, 3] = rng.normal(size=3)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    return fixed, axis


def random_serial_chain(seed: int = 7, n: int = 5):
    """A general serial chain with nothing special about it: random fixed transforms, random unit
    axes, revolute and prismatic joints, offsets and limits (no base or tool)."""
    from optframe.ik import SerialChain

    rng = np.random.default_rng(seed)
    fixed, axis = _random_frames(rng, n)
    revolute = [True, False, True, True, False][:n]
    return SerialChain(
        fixed=fixed, axis=axis, revolute=revolute, offset=rng.normal(size=n), lower=-np.ones(n), upper=np.ones(n)
    )


def random_mixed_chain(seed: int, n: int = 5):
    """A random serial chain of ``n`` joints, each revolute with probability 0.7 (else prismatic),
    random unit axes, fixed transforms and offsets, limits +-1.5: a family for success rates."""
    from optframe.ik import SerialChain

    rng = np.random.default_rng(seed)
    fixed, axis = _random_frames(rng, n)
    return SerialChain(
        fixed=fixed,
        axis=axis,
        revolute=list(rng.random(n) < 0.7),
        offset=rng.normal(size=n),
        lower=np.full(n, -1.5),
        upper=np.full(n, 1.5),
    )


def load_script(path):
    """A standalone script (docs/*.py, studies/*.py) imported as a module, for its functions."""
    import importlib.util
    from pathlib import Path

    path = Path(path)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def corner_sphere(X):
    """A sphere whose minimum (1, 1, 1) is the corner of the box ``[-1, 1]^3``."""
    return ((X - 1.0) ** 2).sum(axis=1)


def corner_problem(rec: Recorder) -> optframe.Problem:
    """``rec`` (recording :func:`corner_sphere`) on ``[-1, 1]^3``: a method keeps pushing at the bound."""
    return optframe.FunctionProblem(
        rec.fun, [(-1.0, 1.0)] * 3, vectorized=True, name="corner", f_star=0.0, x_star=np.ones(3)
    )


def check_budget_exact_and_box_never_left(spec: str, budget: int, *, restarted: bool, seed: int = 1) -> None:
    """Run ``spec`` on :func:`corner_problem` with ``max_evals=budget``, counting independently:
    never past the budget, never outside the box, and the whole budget used when ``restarted``."""
    rec = Recorder(corner_sphere)
    result = optframe.make_algorithm(spec).run(
        corner_problem(rec), seed=seed, stopping=optframe.Stopping(max_evals=budget)
    )
    pts = rec.all_points
    assert rec.nfev == result.nfev <= budget
    assert np.all(pts >= -1.0) and np.all(pts <= 1.0)
    if restarted:  # restarts use every evaluation
        assert rec.nfev == budget
