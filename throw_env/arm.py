"""The 7-DoF throwing arm: joint names and limits, forward kinematics of the
ball centre, its Jacobian, and inverse kinematics along whole paths.

The model is ``assets/scene.xml`` (which includes ``assets/arm.xml``). World
frame: z up, the arm throws towards +x in the plane y = 0; the shoulder joint
centre is at (-0.5, 0, 1.6) m. The kinematic point of interest is the site
``ball_site``, the centre of the ball while it is held, 0.10 m beyond the
wrist centre (upper arm 0.30 m, forearm 0.28 m: maximum reach 0.68 m).

Units: metres, radians, newton metres.

Kinematic queries (:meth:`Arm.ball_position`, :meth:`Arm.ball_jacobian`,
:meth:`Arm.inverse_kinematics`) run on a private ``MjData``; they never change
:attr:`Arm.data`, which is left to the caller for simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

__all__ = ["DEFAULT_MODEL_PATH", "IK_JOINT_WEIGHTS", "JOINT_NAMES", "Arm", "IKResult"]

#: The scene loaded by default (arm, floor, ball, basket, camera "side").
DEFAULT_MODEL_PATH: Path = Path(__file__).resolve().parent / "assets" / "scene.xml"

#: The arm's hinge joints, proximal to distal; the motor actuators carry the same names.
JOINT_NAMES: tuple[str, ...] = (
    "shoulder_flex",
    "shoulder_abd",
    "shoulder_rot",
    "elbow",
    "wrist_pron",
    "wrist_flex",
    "wrist_dev",
)

#: Default weights of the posture cost sum_i w_i (q_i - q_rest_i)^2 that the IK
#: minimises among all postures reaching a target. Large weights keep a joint
#: near its rest angle: the out-of-plane joints (abduction, rotations,
#: deviation) and the wrist are stiff, so planar paths are solved in the plane
#: mostly by shoulder flexion and elbow, in one consistent posture style.
IK_JOINT_WEIGHTS: tuple[float, ...] = (1.0, 4.0, 4.0, 1.0, 4.0, 2.0, 4.0)

NQ_ARM = len(JOINT_NAMES)
_EYE3 = np.eye(3)
_MAX_STEP = 0.5  # rad, cap on one IK step
_POLISH_ITER = 20  # position-only iterations after max_iter without posture convergence
_N_RANDOM_SEEDS = 8  # restart seeds (besides mid-range) for targets the warm start misses


@dataclass(frozen=True)
class _IKOptions:
    rest: np.ndarray
    winv: np.ndarray
    lam2: float
    gain: float
    tol: float
    step_tol: float
    max_iter: int


@dataclass(frozen=True)
class IKResult:
    """Result of :meth:`Arm.inverse_kinematics` for a path of n targets.

    Attributes:
        q: (n, 7) joint angles in rad, ordered as :data:`JOINT_NAMES`.
        residual: (n,) distance in m between the reached ball centre and the target.
        converged: (n,) True where ``residual < tol``.
        posture_converged: (n,) True where, in addition, the posture iteration
            settled (joint step below ``step_tol``) on the minimum-cost posture.
        iterations: (n,) iterations used per target.
    """

    q: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    posture_converged: np.ndarray
    iterations: np.ndarray

    @property
    def max_residual(self) -> float:
        """Largest residual along the path, in m."""
        return float(self.residual.max()) if self.residual.size else 0.0


def _as_array(value: object, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """Converts ``value`` to a finite float64 array of ``shape`` (None = any length)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array of shape {_fmt(shape)}") from exc
    if arr.ndim != len(shape) or any(
        want is not None and have != want for have, want in zip(arr.shape, shape, strict=True)
    ):
        raise ValueError(f"{name} must have shape {_fmt(shape)}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def _fmt(shape: tuple[int | None, ...]) -> str:
    """Formats a shape with None shown as n: (n, 3)."""
    dims = ["n" if s is None else str(s) for s in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


class Arm:
    """Kinematics of the throwing arm in a MuJoCo model.

    Args:
        model_path: MJCF file to load; defaults to the package's ``scene.xml``.
            The model must contain the hinge joints :data:`JOINT_NAMES`, motor
            actuators of the same names, the site ``ball_site`` and a keyframe
            ``home``.

    Attributes:
        model: the compiled ``mujoco.MjModel``.
        data: an ``mujoco.MjData`` for the caller (reset to the ``home`` keyframe).
        joint_names: the 7 joint names.
        lower, upper: (7,) joint limits in rad.
        torque_limits: (7,) symmetric actuator torque limits in N m.
        rest_posture: (7,) the ``home`` keyframe in rad: the arm hanging down
            slightly forward with the elbow a little bent.
        shoulder_position: (3,) world position of the shoulder joint centre in m.
        qpos_indices, dof_indices: (7,) addresses of the arm's joints in
            ``data.qpos`` and ``data.qvel``.
    """

    def __init__(self, model_path: str | Path | None = None) -> None:
        path = Path(model_path) if model_path is not None else DEFAULT_MODEL_PATH
        if not path.is_file():
            raise FileNotFoundError(f"MJCF model not found: {path}")
        self.model_path: Path = path
        self.model: mujoco.MjModel = mujoco.MjModel.from_xml_path(str(path))
        m = self.model

        self.joint_names: tuple[str, ...] = JOINT_NAMES
        joint_ids = []
        for name in JOINT_NAMES:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ValueError(f"{path}: joint {name!r} not found")
            if m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"{path}: joint {name!r} must be a hinge")
            joint_ids.append(jid)
        self.joint_ids = np.array(joint_ids, dtype=np.int64)
        self.qpos_indices = m.jnt_qposadr[self.joint_ids].astype(np.int64)
        self.dof_indices = m.jnt_dofadr[self.joint_ids].astype(np.int64)
        self.lower = m.jnt_range[self.joint_ids, 0].copy()
        self.upper = m.jnt_range[self.joint_ids, 1].copy()

        actuator_ids = []
        for name in JOINT_NAMES:
            aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if aid < 0:
                raise ValueError(f"{path}: actuator {name!r} not found")
            actuator_ids.append(aid)
        self.actuator_ids = np.array(actuator_ids, dtype=np.int64)
        self.torque_limits = np.abs(m.actuator_forcerange[self.actuator_ids]).min(axis=1)

        self.ball_site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        if self.ball_site_id < 0:
            raise ValueError(f"{path}: site 'ball_site' not found")
        key_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key_id < 0:
            raise ValueError(f"{path}: keyframe 'home' not found")
        self.home_key_id = key_id
        self.rest_posture = m.key_qpos[key_id, self.qpos_indices].copy()

        self.data: mujoco.MjData = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, self.data, key_id)
        mujoco.mj_forward(m, self.data)

        self._kin = mujoco.MjData(m)
        self._jacp = np.zeros((3, m.nv))
        mujoco.mj_kinematics(m, self._kin)
        self.shoulder_position = self._kin.xanchor[self.joint_ids[0]].copy()

        seeds = np.random.default_rng(0).uniform(self.lower, self.upper, (_N_RANDOM_SEEDS, NQ_ARM))
        self._restart_seeds = np.vstack([(self.lower + self.upper) / 2, seeds])

        for arr in (
            self.lower,
            self.upper,
            self.torque_limits,
            self.rest_posture,
            self.shoulder_position,
        ):
            arr.flags.writeable = False

    # ------------------------------------------------------------------ FK
    def _check_q(self, q: object, name: str = "q") -> np.ndarray:
        return _as_array(q, (NQ_ARM,), name)

    def _fk(self, q: np.ndarray) -> np.ndarray:
        kin = self._kin
        kin.qpos[self.qpos_indices] = q
        mujoco.mj_kinematics(self.model, kin)
        return kin.site_xpos[self.ball_site_id]

    def _fk_jac(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m, kin = self.model, self._kin
        kin.qpos[self.qpos_indices] = q
        mujoco.mj_kinematics(m, kin)
        mujoco.mj_comPos(m, kin)
        mujoco.mj_jacSite(m, kin, self._jacp, None, self.ball_site_id)
        return kin.site_xpos[self.ball_site_id].copy(), self._jacp[:, self.dof_indices]

    def ball_position(self, q: np.ndarray) -> np.ndarray:
        """World position (3,) in m of the held ball's centre for joint angles q (7,) in rad."""
        return self._fk(self._check_q(q)).copy()

    def ball_positions(self, qs: np.ndarray) -> np.ndarray:
        """Ball-centre positions (n, 3) in m for a batch of postures qs (n, 7) in rad."""
        qs = _as_array(qs, (None, NQ_ARM), "qs")
        out = np.empty((qs.shape[0], 3))
        for i, q in enumerate(qs):
            out[i] = self._fk(q)
        return out

    def ball_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian (3, 7) in m/rad of the ball centre's world position w.r.t. the joint angles."""
        return self._fk_jac(self._check_q(q))[1]

    def ball_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """World velocity (3,) in m/s of the held ball's centre at angles q, rates qd (rad/s)."""
        qd = _as_array(qd, (NQ_ARM,), "qd")
        return self.ball_jacobian(q) @ qd

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether postures q (..., 7) lie inside the joint limits shrunk by ``margin`` rad."""
        q = np.asarray(q, dtype=np.float64)
        return np.all((q >= self.lower + margin) & (q <= self.upper - margin), axis=-1)

    # ------------------------------------------------------------------ IK
    def inverse_kinematics(
        self,
        targets: np.ndarray,
        q0: np.ndarray | None = None,
        *,
        tol: float = 1e-5,
        max_iter: int = 100,
        damping: float = 1e-3,
        nullspace_gain: float = 1.0,
        step_tol: float = 1e-8,
        weights: np.ndarray | None = None,
        rest: np.ndarray | None = None,
    ) -> IKResult:
        """Inverse kinematics of the ball-centre position along a path.

        Each target is solved by a weighted damped-least-squares (Levenberg-
        Marquardt style) iteration warm-started from the previous target's
        solution. Among the postures that reach a target (the arm is
        redundant: 7 joints, 3 task coordinates) it converges to the one
        closest to the rest posture in the metric ``sum_i w_i (q_i - rest_i)^2``:

            dq = W^-1 J^T (J W^-1 J^T + damping^2 I)^-1 e
                 + nullspace_gain * (I - W^-1 J^T (J W^-1 J^T)^-1 J) (rest - q)

        with e the position error. The null-space projector is undamped, so
        the damping does not bias the converged solution. Joint limits are an
        active set within each step: a joint whose step would leave its range
        is moved onto the limit and the step is re-solved with the other
        joints, so every iterate lies inside the limits. Steps are capped at
        0.5 rad; if the posture correction starts to grow once the target is
        reached, its gain is halved (the solution does not change, only the
        convergence). A target the warm start cannot reach within ``max_iter``
        (a joint-limit local minimum, far from the previous target) is retried
        from fixed seeds (mid-range posture first), which breaks continuity
        only there.

        For a smooth path the solutions form a smooth joint trajectory (the
        solution is a smooth function of the target, iterated to ``step_tol``),
        so they can be differentiated twice.

        Args:
            targets: (n, 3) world positions of the ball centre in m, or (3,).
            q0: (7,) initial guess for the first target in rad; defaults to
                the rest posture.
            tol: position tolerance in m (> 0).
            max_iter: iteration cap per target (>= 1).
            damping: damping factor in m (>= 0) of the task step.
            nullspace_gain: in [0, 1]; the fraction of the posture correction
                applied per iteration (1 converges to the minimum-cost posture).
            step_tol: the iteration stops when the residual is below ``tol``
                and the joint step is below ``step_tol`` rad.
            weights: (7,) positive posture weights; default :data:`IK_JOINT_WEIGHTS`.
            rest: (7,) posture pulled towards, in rad; default :attr:`rest_posture`.

        Returns:
            An :class:`IKResult` (``q`` (n, 7), ``residual`` (n,), ``converged``,
            ``posture_converged``, ``iterations``); for a single (3,) target
            the arrays have n = 1. Unreachable targets give the closest
            posture found and ``converged`` False; no exception.

        Raises:
            ValueError: on wrong shapes, non-finite values or bad options.
        """
        if np.ndim(targets) == 1:
            targets = _as_array(targets, (3,), "targets")[None, :]
        else:
            targets = _as_array(targets, (None, 3), "targets")
        q = self.rest_posture.copy() if q0 is None else self._check_q(q0, "q0").copy()
        rest_q = self.rest_posture if rest is None else self._check_q(rest, "rest")
        w = _as_array(IK_JOINT_WEIGHTS if weights is None else weights, (NQ_ARM,), "weights")
        if np.any(w <= 0):
            raise ValueError("weights must be positive")
        if not tol > 0:
            raise ValueError(f"tol must be > 0 (m), got {tol}")
        if not step_tol >= 0:
            raise ValueError(f"step_tol must be >= 0 (rad), got {step_tol}")
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter must be an integer >= 1, got {max_iter}")
        if not damping >= 0:
            raise ValueError(f"damping must be >= 0 (m), got {damping}")
        if not 0.0 <= nullspace_gain <= 1.0:
            raise ValueError(f"nullspace_gain must be in [0, 1], got {nullspace_gain}")

        opts = _IKOptions(
            rest=np.asarray(rest_q, dtype=np.float64),
            winv=1.0 / w,
            lam2=float(damping) ** 2,
            gain=float(nullspace_gain),
            tol=float(tol),
            step_tol=float(step_tol),
            max_iter=int(max_iter),
        )
        q = np.clip(q, self.lower, self.upper)
        n = targets.shape[0]
        q_out = np.empty((n, NQ_ARM))
        res_out = np.empty(n)
        post_out = np.zeros(n, dtype=bool)
        it_out = np.zeros(n, dtype=np.int64)
        for i in range(n):
            target = targets[i]
            q_i, err, done, iters = self._solve_one(target, q, opts)
            if err >= tol:
                # The warm start ended in a joint-limit local minimum: restart
                # from fixed seeds (mid-range first), keep the best.
                for seed in self._restart_seeds:
                    q_s, err_s, done_s, it_s = self._solve_one(target, seed, opts)
                    iters += it_s
                    if err_s < err:
                        q_i, err, done = q_s, err_s, done_s
                    if err < tol:
                        break
            q = q_i
            q_out[i] = q
            res_out[i] = err
            post_out[i] = done
            it_out[i] = iters
        return IKResult(
            q=q_out,
            residual=res_out,
            converged=res_out < tol,
            posture_converged=post_out,
            iterations=it_out,
        )

    def _solve_one(
        self, target: np.ndarray, q: np.ndarray, o: _IKOptions
    ) -> tuple[np.ndarray, float, bool, int]:
        """Solves one target from q; returns (q, residual m, posture settled, iterations)."""
        q, err, done, iters = self._iterate(target, q, o, o.gain, o.max_iter)
        if not done and err >= o.tol:
            # Out of iterations: at least reach the position, without posture pull.
            q, err, _, extra = self._iterate(target, q, o, 0.0, _POLISH_ITER)
            iters += extra
        return q, err, done, iters

    def _iterate(
        self, target: np.ndarray, q: np.ndarray, o: _IKOptions, gain: float, max_iter: int
    ) -> tuple[np.ndarray, float, bool, int]:
        """Levenberg-Marquardt iterations: a step that increases the position
        error (beyond ``tol``) is rejected, the damping raised tenfold and the
        posture gain halved; accepted steps lower the damping back towards
        ``o.lam2``. Returns (q, residual m, posture settled, iterations)."""
        fk_jac = self._fk_jac
        lam2 = o.lam2
        prev_ns = np.inf
        p, jac = fk_jac(q)
        e = target - p
        err = float(np.sqrt(e @ e))
        for iters in range(1, max_iter + 1):
            dq, ns = self._ik_step(q, jac, e, o.rest, o.winv, lam2, gain)
            step = float(np.sqrt(dq @ dq))
            if err < o.tol and (step < o.step_tol or gain == 0.0):
                return q, err, gain > 0.0, iters
            # Once the target is (nearly) reached, a growing posture correction
            # means the fixed-point iteration overshoots (posture far from rest,
            # strongly curved kinematics): halve the gain; the fixed point stays.
            if err < 1e-3:
                if ns > prev_ns and gain > 1e-3:
                    gain *= 0.5
                prev_ns = ns
            else:
                prev_ns = np.inf
            if step > _MAX_STEP:
                dq *= _MAX_STEP / step
            q_try = q + dq
            p_try, jac_try = fk_jac(q_try)
            e_try = target - p_try
            err_try = float(np.sqrt(e_try @ e_try))
            if err_try <= max(err, o.tol):
                q, jac, e, err = q_try, jac_try, e_try, err_try
                lam2 = max(lam2 * 0.01, o.lam2)
            else:
                lam2 = min(max(lam2, 1e-8) * 100.0, 1.0)
                gain *= 0.5
        return q, err, False, max_iter

    def _ik_step(
        self,
        q: np.ndarray,
        jac: np.ndarray,
        e: np.ndarray,
        rest_q: np.ndarray,
        winv: np.ndarray,
        lam2: float,
        gain: float,
    ) -> tuple[np.ndarray, float]:
        """One IK step with joint limits as an active set.

        Returns the joint step (7,) and the norm of the (un-scaled) null-space
        posture correction. Joints whose step would cross a limit are moved
        exactly onto it and the task is re-solved with the others (at most 7
        rounds), so the step always stays inside the limits.
        """
        lo, hi = self.lower, self.upper
        free = np.ones(NQ_ARM, dtype=bool)
        fixed = np.zeros(NQ_ARM)
        eye3 = _EYE3
        dq = fixed
        ns_norm = 0.0
        for _ in range(NQ_ARM + 1):
            jw = jac * (winv * free)  # J W^-1 restricted to the free joints
            b = jw @ jac.T
            e_free = e - jac @ fixed
            task = jw.T @ np.linalg.solve(b + lam2 * eye3, e_free)
            d_rest = (rest_q - q) * free
            ns = d_rest - jw.T @ np.linalg.solve(b + 1e-12 * eye3, jac @ d_rest)
            ns_norm = float(np.sqrt(ns @ ns))
            dq = task + gain * ns + fixed
            q_new = q + dq
            out = free & ((q_new < lo) | (q_new > hi))
            if not out.any():
                break
            fixed[out] = np.clip(q_new[out], lo[out], hi[out]) - q[out]
            free &= ~out
            if not free.any():
                dq = fixed
                break
        return dq, ns_norm
