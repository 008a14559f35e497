"""Damped-least-squares inverse kinematics of one Baxter arm, with Pinocchio.

The solver follows Pinocchio's own IK example: the error is the body twist
``log6(current^-1 * target)``, the step is ``J^T (J J^T + lambda^2 I)^-1 err`` with the tool
frame's local Jacobian (the ``Jlog6`` correction is left out: it changes the path, not the
fixed point, and costs more than the iterations it saves), and the configuration is updated
with ``pin.integrate`` and clamped to the URDF joint limits.  Joints pinned at a limit and pushed outwards are frozen for the step
(an active set), so the solver slides along the limits instead of stalling.  Several seeds are
tried, the tuck-arms posture first.  The answer is an :class:`IKResult`, never an exception.

References
----------
Thesis section 3.2.2 (IK fails inside the W1 dead zone), 3.2.3 ("this does not guarantee that
the IK will be found").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..transforms import check_pose
from .baxter import UNTUCK_Q, W1_INDEX, BaxterArm, load_arm

__all__ = ["IKParams", "IKResult", "solve_ik", "solve_grasp_ik", "pregrasp_pose", "pose_error"]


@dataclass(frozen=True)
class IKParams:
    """Parameters of the damped-least-squares IK.

    Parameters
    ----------
    max_iter : int
        Iterations per seed.
    pos_tol, rot_tol : float
        Success thresholds on the position (m) and rotation (rad) error.
    damping : float
        Damping ``lambda`` of the least-squares step.
    max_step : float
        Largest joint change per iteration (rad).
    n_library_seeds : int
        Seeds taken from a fixed library of random configurations, those whose tool pose is
        nearest the target (:meth:`~graspkit.robot.baxter.BaxterArm.nearest_seeds`), tried
        right after the tuck-arms posture.
    n_random_seeds : int
        Random seeds tried last.
    pregrasp_distance : float
        How far the pre-grasp backs off along the approach (m); the thesis's 10 cm.
    stall_iter : int
        Stop a seed whose error has not improved by 1 % over this many iterations.

    References
    ----------
    Thesis section 3.2.2.
    """

    max_iter: int = 80
    pos_tol: float = 1e-3
    rot_tol: float = 1e-2
    damping: float = 1e-2
    max_step: float = 0.8
    n_library_seeds: int = 3
    n_random_seeds: int = 2
    pregrasp_distance: float = 0.10
    stall_iter: int = 10

    def __post_init__(self) -> None:
        if self.max_iter < 1:
            raise InvalidParameterError(f"max_iter must be >= 1, got {self.max_iter}")
        if not (self.pos_tol > 0 and self.rot_tol > 0):
            raise InvalidParameterError(f"pos_tol and rot_tol must be > 0, got {self.pos_tol}, {self.rot_tol}")
        if not self.damping >= 0:
            raise InvalidParameterError(f"damping must be >= 0, got {self.damping}")
        if not self.max_step > 0:
            raise InvalidParameterError(f"max_step must be > 0 rad, got {self.max_step}")
        if self.n_random_seeds < 0 or self.n_library_seeds < 0:
            raise InvalidParameterError(
                f"n_random_seeds and n_library_seeds must be >= 0, got {self.n_random_seeds}, {self.n_library_seeds}")
        if not 0 <= self.pregrasp_distance <= 0.5:
            raise InvalidParameterError(f"pregrasp_distance must be in [0, 0.5] m, got {self.pregrasp_distance}")
        if self.stall_iter < 2:
            raise InvalidParameterError(f"stall_iter must be >= 2, got {self.stall_iter}")


@dataclass
class IKResult:
    """Outcome of an IK query (a result, not an exception).

    Attributes
    ----------
    q : (7,) float
        Best configuration found (rad, S0..W2); the solution when ``success``.
    success : bool
        Pose error under the tolerances, every joint inside its limits.
    error : float
        Final pose error ``||(dp, dR)||`` with ``dp`` in m and ``dR`` in rad.
    reason : str
        ``"ok"``, ``"no_convergence"``, or ``"w1_limit"`` (the best attempt was pinned at a W1
        limit, the thesis's dead zone).
    pos_error, rot_error : float
        Position (m) and rotation (rad) parts of the error.
    iterations : int
        Iterations used over all seeds.
    seed : int
        Index of the seed that gave ``q`` (0 = tuck-arms).
    """

    q: np.ndarray
    success: bool
    error: float
    reason: str
    pos_error: float = float("nan")
    rot_error: float = float("nan")
    iterations: int = 0
    seed: int = -1
    extra: dict = field(default_factory=dict)

    def __iter__(self):  # allows ``q, success, error, reason = solve_ik(...)``
        return iter((self.q, self.success, self.error, self.reason))


def pose_error(arm: BaxterArm, q: Any, target: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) error of the tool at ``q`` against ``target`` (4, 4)."""
    T = arm.fk(q)
    dp = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    c = (np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2
    return dp, float(np.arccos(np.clip(c, -1.0, 1.0)))


def pregrasp_pose(tool2base: np.ndarray, distance: float = 0.10) -> np.ndarray:
    """Poses backed off by ``distance`` (m) along their approach (tool -z); ``(..., 4, 4)``."""
    T = np.array(tool2base, dtype=np.float64, copy=True)
    T[..., :3, 3] -= distance * T[..., :3, 2]
    return T


def seed_order(arm: BaxterArm, target: np.ndarray, p: IKParams, rng: Any,
               extra: Sequence[np.ndarray] = ()) -> Iterator[np.ndarray]:
    """Start configurations in the order tried: tuck-arms, library, ``extra``, untucked, random.

    A generator: the library look-up and the random draws happen only when the earlier seeds
    failed.  ``rng`` is anything :func:`graspkit.planners.as_rng` accepts.
    """
    from .._validate import as_rng

    yield arm.tuck
    if p.n_library_seeds:
        yield from arm.nearest_seeds(target, p.n_library_seeds)
    for s in extra:
        yield np.asarray(s, dtype=np.float64).reshape(7)
    yield UNTUCK_Q[arm.arm]
    if p.n_random_seeds:
        gen = as_rng(rng)
        lo, hi = arm.lower, arm.upper
        for _ in range(p.n_random_seeds):
            yield lo + (hi - lo) * gen.random(7)


def _dls(arm: BaxterArm, target: Any, q0: np.ndarray, p: IKParams, lower: np.ndarray, upper: np.ndarray,
         *, start_iter: int = 1, best: float = np.inf, best_it: int = 0) -> tuple[np.ndarray, float, float, int]:
    """One DLS descent from ``q0``; returns (q, pos_err, rot_err, iterations).

    The loop body is a handful of Pinocchio C++ calls and a 6x6 Cholesky solve (LAPACK
    ``dposv``); Python overhead is kept to a few microseconds per iteration.  ``start_iter``,
    ``best`` and ``best_it`` continue a descent that :func:`~graspkit.robot.ik_batch.dls_batch`
    began (iteration number, best error so far and where it was reached).
    """
    import pinocchio as pin
    from scipy.linalg.lapack import dposv  # here, not at import: the robot needs no SciPy otherwise

    model, data, fid = arm.model, arm.data, arm.tool_frame
    q = np.minimum(np.maximum(q0, lower), upper)
    lam2_eye = (p.damping ** 2) * np.eye(6)
    lo_edge, hi_edge = lower + 1e-9, upper - 1e-9
    pos_tol2, rot_tol2 = p.pos_tol ** 2, p.rot_tol ** 2
    it = 0
    pe2 = re2 = np.inf
    for it in range(start_iter, p.max_iter + 1):
        pin.computeJointJacobians(model, data, q)  # also the forward kinematics
        iMd = pin.updateFramePlacement(model, data, fid).actInv(target)
        err = pin.log6(iMd).vector  # body twist from the tool to the target, (v, w)
        v, w = err[:3], err[3:]
        pe2, re2 = float(v @ v), float(w @ w)
        if pe2 < pos_tol2 and re2 < rot_tol2:
            return q, math.sqrt(pe2), math.sqrt(re2), it
        e = math.sqrt(pe2) + math.sqrt(re2)
        if e < 0.99 * best:
            best, best_it = e, it
        elif it - best_it >= p.stall_iter:
            break
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)  # d(log6)/dq ~ J near the target
        dq = J.T @ dposv(J @ J.T + lam2_eye, err)[1]
        # active set: freeze joints at a limit that the step pushes further out
        blocked = ((q <= lo_edge) & (dq < 0)) | ((q >= hi_edge) & (dq > 0))
        if blocked.any():
            J[:, blocked] = 0.0
            dq = J.T @ dposv(J @ J.T + lam2_eye, err)[1]
            dq[blocked] = 0.0
        n = np.abs(dq).max()
        if n > p.max_step:
            dq *= p.max_step / n
        q = np.minimum(np.maximum(pin.integrate(model, q, dq), lower), upper)
    return q, math.sqrt(pe2), math.sqrt(re2), it


def solve_ik(
    target: np.ndarray,
    arm: str | BaxterArm = "left",
    *,
    mount: Any = None,
    seeds: Sequence[np.ndarray] | None = None,
    params: IKParams | None = None,
    rng: None | int | np.random.Generator = 0,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    seed_first: bool = False,
) -> IKResult:
    """Solve the IK of one tool pose.

    Parameters
    ----------
    target : (4, 4) float
        Wanted ``tool2base`` pose of the tool centre point.
    arm : "left", "right" or BaxterArm
        The arm (a loaded :class:`BaxterArm` skips the cache look-up).
    mount : ToolMount, "thesis" or "stock", optional
        Tool mount when ``arm`` is a name.
    seeds : sequence of (7,) float, optional
        Extra start configurations, tried after the tuck-arms posture and the library seeds
        (or before everything when ``seed_first``).
    params : IKParams, optional
        Solver parameters.
    rng : None, int or Generator
        For the random seeds.
    lower, upper : (7,) float, optional
        Joint limits to use instead of the URDF's (e.g. to diagnose a W1 dead zone).
    seed_first : bool
        Try ``seeds`` before the tuck-arms posture (a warm start).

    Returns
    -------
    IKResult
        ``(q, success, error, reason)`` and details.

    References
    ----------
    Thesis section 3.2.2.
    """
    import itertools

    import pinocchio as pin

    a = arm if isinstance(arm, BaxterArm) else load_arm(arm, mount)
    p = params or IKParams()
    T = check_pose(target, name="target")
    if T.shape != (4, 4):
        raise InvalidParameterError(f"target must be one (4, 4) pose, got shape {T.shape}")
    lo = a.lower if lower is None else np.asarray(lower, dtype=np.float64)
    hi = a.upper if upper is None else np.asarray(upper, dtype=np.float64)
    tgt = pin.SE3(T)
    extra = [np.asarray(s, dtype=np.float64).reshape(7) for s in (seeds or ())]
    if seed_first:
        order = itertools.chain(extra, seed_order(a, T, p, rng))
    else:
        order = seed_order(a, T, p, rng, extra)
    res = descend_seeds(a, tgt, order, p, lo, hi)
    if not res.success:
        at_w1 = min(abs(res.q[W1_INDEX] - lo[W1_INDEX]), abs(res.q[W1_INDEX] - hi[W1_INDEX])) < 1e-3
        res.reason = "w1_limit" if at_w1 else "no_convergence"
    return res


def descend_seeds(arm: Any, target: Any, seeds: Any, p: IKParams, lower: np.ndarray, upper: np.ndarray) -> IKResult:
    """The damped least-squares descent from each seed in turn, until one meets the tolerances.

    Returns the first solution, or the best failed attempt (smallest position + rotation error)
    with ``reason="no_convergence"``; ``iterations`` counts every seed's iterations."""
    total = 0
    best = None
    for k, q0 in enumerate(seeds):
        q, pe, re, it = _dls(arm, target, q0, p, lower, upper)
        total += it
        if best is None or pe + re < best[1] + best[2]:
            best = (q, pe, re, k)
        if pe < p.pos_tol and re < p.rot_tol:
            return IKResult(q, True, float(np.hypot(pe, re)), "ok", pe, re, total, k)
    if best is None:
        raise InvalidParameterError("no IK seed to start from")
    q, pe, re, k = best
    return IKResult(q, False, float(np.hypot(pe, re)), "no_convergence", pe, re, total, k)


def solve_grasp_ik(
    target: np.ndarray,
    arm: str | BaxterArm = "left",
    *,
    mount: Any = None,
    seeds: Sequence[np.ndarray] | None = None,
    params: IKParams | None = None,
    rng: None | int | np.random.Generator = 0,
    seed_first: bool = False,
) -> tuple[IKResult, IKResult | None]:
    """IK of a grasp and of its pre-grasp (``pregrasp_distance`` back along the approach).

    The grasp is solved first; the pre-grasp starts from the grasp's solution, so both lie on
    the same arm branch.  Returns ``(grasp_result, pregrasp_result)``; the second is ``None``
    when the grasp already failed.

    References
    ----------
    Thesis section 3.2.2.
    """
    a = arm if isinstance(arm, BaxterArm) else load_arm(arm, mount)
    p = params or IKParams()
    res = solve_ik(target, a, seeds=seeds, params=p, rng=rng, seed_first=seed_first)
    if not res.success:
        return res, None
    pre_params = IKParams(**{**p.__dict__, "n_random_seeds": 0, "n_library_seeds": 0})
    pre = solve_ik(pregrasp_pose(target, p.pregrasp_distance), a, seeds=[res.q], params=pre_params,
                   rng=rng, seed_first=True)
    return res, pre
