"""The onboard camera as the deck sensor of a simulation: frames at ``camera.frame_rate``, each rendered at
its exposure time, detected, and delivered ``camera.latency`` later, stamped with its exposure time.

:meth:`CameraDeckSensor.measure` is called at the control rate with the time and the vehicle's true state.
It renders every frame exposed since the last call whose latency has elapsed, with the vehicle's state at
the exposure time (linear interpolation of the states it was given, attitude by normalised quaternion
interpolation) and the true deck pose then; the board pose found in the image is moved to the world frame
with the vehicle state the onboard estimator gives at the exposure time: the truth, or with
``[state_estimate]`` not exact its model (delayed, biased, noisy:
:class:`~rvhmpc.plants.state_estimate.StateEstimate`, an independent draw of its noise from the
controller's, the same bias and latency). A frame with no marker is a dropout: no measurement, and the
deck EKF predicts through it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.config.camera import CameraConfig
from rvhmpc.platform.camera.board import FiducialBoard
from rvhmpc.platform.camera.detect import BoardDetector, BoardPose
from rvhmpc.platform.camera.geometry import matrix_to_euler, mount_rotation, project
from rvhmpc.platform.camera.intrinsics import Intrinsics
from rvhmpc.platform.camera.render import Frame, noise_bank, render_frame
from rvhmpc.platform.camera.view import check_camera_view
from rvhmpc.platform.state import DeckMotion
from rvhmpc.rotations import euler_to_matrix
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = [
    "CameraDeckSensor",
    "CameraSample",
    "annotated",
    "camera_world_pose",
    "deck_measurement",
    "interpolate_state",
]

log = logging.getLogger(__name__)

#: Step of the numerical derivative of the Euler angles with respect to the rotation vector [rad].
EULER_JACOBIAN_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class CameraSample:
    """One frame of the camera: what it measured against the truth (the report's rows).

    Attributes
    ----------
    t : float  [s]
        Exposure time.
    height : float  [m]
        Camera height above the deck plane, along the deck normal.
    n_markers : int
        Markers detected (0: a dropout).
    position_error : float  [m]
        |measured - true| deck-centre position (nan for a dropout).
    angle_error : float  [rad]
        Largest |measured - true| Euler angle (nan for a dropout).
    position_std : float  [m]
        sqrt of the trace of the measurement's position covariance (nan for a dropout).
    truth : (6,) ndarray  [m, rad]
        True deck position and Euler angles.
    measured : (6,) ndarray or None  [m, rad]
        Measured ones (None for a dropout).
    image : (h, w, 3) uint8 ndarray or None
        The frame with the detected markers drawn (kept on a few frames only: the report's strip).
    """

    t: float
    height: float
    n_markers: int
    position_error: float
    angle_error: float
    position_std: float
    truth: NDArray[np.float64] | None = None
    measured: NDArray[np.float64] | None = None
    image: NDArray[np.uint8] | None = None


def annotated(frame: Frame, pose: BoardPose | None) -> NDArray[np.uint8] | None:
    """The frame in colour with the detected markers outlined and their ids (OpenCV's drawing); None for
    an empty region of interest (the deck out of view)."""
    from rvhmpc.platform.camera._cv import cv2

    if frame.image.size == 0:
        return None
    cv = cv2()
    img = cv.cvtColor(frame.image, cv.COLOR_GRAY2BGR)
    if pose is not None and pose.n_markers:
        c = (pose.corners + 0.5) * frame.scale - 0.5 - frame.offset
        cv.aruco.drawDetectedMarkers(img, [x[None].astype(np.float32) for x in c], pose.ids.reshape(-1, 1))
    return img


def deck_measurement(
    pose: BoardPose, R_wc: NDArray[np.float64], p_wc: NDArray[np.float64], t: float
) -> DeckMeasurement:
    """The world-frame deck measurement of a camera-frame board pose seen from camera pose (R_wc, p_wc).

    p_wd = p_wc + R_wc t_cd and R_wd = R_wc R_cd; the (rvec, tvec) covariance maps through the Jacobian
    [[0, R_wc], [d euler / d rvec, 0]] (the Euler part by central differences).
    """
    from rvhmpc.platform.camera._cv import cv2

    cv = cv2()
    R_wd = R_wc @ pose.R_cd
    G = np.zeros((6, 6))
    G[:3, 3:] = R_wc
    for j in range(3):
        d = np.zeros(3)
        d[j] = EULER_JACOBIAN_STEP
        up = matrix_to_euler(R_wc @ cv.Rodrigues(pose.rvec + d)[0])
        down = matrix_to_euler(R_wc @ cv.Rodrigues(pose.rvec - d)[0])
        G[3:, j] = (np.angle(np.exp(1j * (up - down)))) / (2 * EULER_JACOBIAN_STEP)
    cov = G @ pose.covariance @ G.T
    return DeckMeasurement(
        t=float(t),
        position=p_wc + R_wc @ pose.t_cd,
        euler=matrix_to_euler(R_wd),
        covariance=0.5 * (cov + cov.T),
    )


def camera_world_pose(
    p_wb: NDArray[np.float64], q_wb: NDArray[np.float64], R_bc: NDArray[np.float64], t_bc: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(R_wc, p_wc) of a camera mounted at (R_bc, t_bc) on a body at position ``p_wb`` [m] with attitude
    quaternion ``q_wb`` (scalar last, :class:`~rvhmpc.types.VehicleState`'s)."""
    R_wb = VehicleState.from_quaternion(0.0, p_wb, np.zeros(3), q_wb).rotation
    return R_wb @ R_bc, p_wb + R_wb @ t_bc


def interpolate_state(a: tuple[float, VehicleState], b: tuple[float, VehicleState], t: float):
    """(position, velocity, quaternion, body rates) at ``t`` between the states given at times a[0], b[0]
    (clamped to [a[0], b[0]]; the attitude by normalised quaternion interpolation)."""
    (ta, sa), (tb, sb) = a, b
    s = 0.0 if tb <= ta else min(max((t - ta) / (tb - ta), 0.0), 1.0)
    qa, qb = sa.quaternion, sb.quaternion
    if np.dot(qa, qb) < 0:
        qb = -qb
    q = (1 - s) * qa + s * qb
    return (
        (1 - s) * sa.position + s * sb.position,
        (1 - s) * sa.velocity + s * sb.velocity,
        q / np.linalg.norm(q),
        (1 - s) * sa.body_rates + s * sb.body_rates,
    )


class CameraDeckSensor:
    """The deck seen by the onboard camera (module docstring).

    Parameters
    ----------
    cam : CameraConfig
    deck : DeckMotion
        The true deck motion.
    deck_size : (float, float)  [m]
        The white deck surface the markers lie on (``deck.size``).
    rng : numpy.random.Generator
        Pixel noise.
    intrinsics : Intrinsics, optional
        Default: :meth:`Intrinsics.from_config` (``cam.calibration``, or the pinhole of ``cam.fov_deg``
        with ``cam.distortion``); the rendering and the detector use its distortion.
    roi : bool
        Render and search only the deck's region of interest (:mod:`~rvhmpc.platform.camera.render`).
    estimate : callable, optional
        ``estimate(t, true_state) -> seen_state``, called once per :meth:`due`: the vehicle state the
        world transform uses (default the truth); the rendering always uses the truth.

    Attributes
    ----------
    samples : list of CameraSample
        Every frame delivered so far.
    last_frame : Frame or None
        The last rendered image (the report's strip of frames keeps a few).
    """

    def __init__(
        self,
        cam: CameraConfig,
        deck: DeckMotion,
        deck_size,
        rng: np.random.Generator,
        intrinsics: Intrinsics | None = None,
        roi: bool = True,
        estimate: Callable[[float, VehicleState], VehicleState] | None = None,
    ) -> None:
        if intrinsics is None:
            intrinsics = Intrinsics.from_config(cam)
        self.cam, self.deck, self.rng, self.roi = cam, deck, rng, roi
        self.estimate = estimate
        self.deck_size = tuple(float(v) for v in deck_size)
        self.intrinsics = intrinsics
        self.board = FiducialBoard.from_config(cam)
        self.detector = BoardDetector(
            self.board, intrinsics.K, intrinsics.dist, cam.corner_std, cam.min_marker_pixels
        )
        self.R_bc = mount_rotation(cam.mount_euler_deg)
        self.t_bc = np.asarray(cam.mount_offset, dtype=float)
        self._bank = noise_bank((intrinsics.width, intrinsics.height), rng) if cam.pixel_noise > 0 else None
        self.reset()

    @classmethod
    def from_config(cls, cfg: Config, deck: DeckMotion, rng: np.random.Generator) -> CameraDeckSensor:
        """The camera of ``cfg.camera`` on the deck of ``cfg.deck.size``; the approach must keep the deck in
        view (:func:`~rvhmpc.platform.camera.view.check_camera_view`)."""
        estimate = None
        if not cfg.state_estimate.exact:  # the estimator's state, with its own noise draws
            from rvhmpc.plants.state_estimate import StateEstimate

            estimate = StateEstimate(cfg.state_estimate, rng.spawn(1)[0])
        sensor = cls(cfg.camera, deck, cfg.deck.size, rng, estimate=estimate)
        check_camera_view(cfg, sensor.intrinsics.K)
        return sensor

    def reset(self) -> None:
        """Forget the vehicle history, the frames and the samples."""
        self._history: list[tuple[float, VehicleState]] = []
        self._seen: list[tuple[float, VehicleState]] = []
        if hasattr(self.estimate, "reset"):
            self.estimate.reset()
        self._next_frame: int | None = None
        self.samples: list[CameraSample] = []
        self.last_frame: Frame | None = None

    @property
    def period(self) -> float:
        return 1.0 / self.cam.frame_rate

    def measure(self, t: float, vehicle: VehicleState | None = None) -> list[DeckMeasurement]:
        """The measurements delivered by time ``t`` [s] since the last call, oldest first (each stamped
        with its exposure time); ``vehicle`` is the vehicle's true state at ``t``."""
        out = []
        for t_exp in self.due(t, vehicle):
            m = self.frame(t_exp)
            if m is not None:
                out.append(m)
        return out

    def due(self, t: float, vehicle: VehicleState | None) -> list[float]:
        """Record the vehicle's state at ``t`` [s]; the exposure times [s] of the frames delivered by ``t``
        since the last call (exposed at least ``camera.latency`` before it), oldest first."""
        if vehicle is None:
            raise ValueError(
                "vehicle: the camera deck sensor needs the vehicle's state (deck.sensor = 'camera')"
            )
        t = float(t)
        self._history.append((t, vehicle))
        if self.estimate is not None:
            self._seen.append((t, self.estimate(t, vehicle)))
        for h in (self._history, self._seen):
            del h[:-8]
        ready = t - self.cam.latency
        if self._next_frame is None:  # the first frame exposed once the vehicle's state is known
            self._next_frame = math.ceil(t / self.period - 1e-9)
        out = []
        while self._next_frame * self.period <= ready + 1e-9:
            out.append(self._next_frame * self.period)
            self._next_frame += 1
        return out

    def _vehicle_at(self, t: float, seen: bool = False):
        h = self._seen if (seen and self.estimate is not None) else self._history
        if t <= h[0][0]:
            return interpolate_state(h[0], h[0], t)
        for a, b in zip(h, h[1:]):
            if a[0] <= t <= b[0]:
                return interpolate_state(a, b, t)
        return interpolate_state(h[-1], h[-1], t)

    def camera_pose(self, t: float, seen: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(R_wc, p_wc): the camera's world pose at ``t`` from the vehicle history (``seen``: from the
        estimated states)."""
        p, _, q, _ = self._vehicle_at(t, seen)
        return camera_world_pose(p, q, self.R_bc, self.t_bc)

    def _blur(self, t: float, R_wc, p_wc, R_wd, p_wd) -> NDArray[np.float64]:
        """Image motion [px] of the deck centre over the exposure centred at ``t``."""
        tau = self.cam.exposure
        if tau <= 0:
            return np.zeros(2)
        _, v, _, w = self._vehicle_at(t)
        d = self.deck.state(t + tau / 2)
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        R_end = R_wc + tau * (R_wc @ self.R_bc.T @ wx @ self.R_bc)  # first order over the exposure
        ends = []
        for R, p, pd in ((R_wc, p_wc, p_wd), (R_end, p_wc + tau * v, np.asarray(d.position))):
            x = R.T @ (pd - p)
            ends.append(project(self.intrinsics.K, x[None])[0] if x[2] > 0 else np.zeros(2))
        return ends[1] - ends[0]

    def render(self, t: float, roi: bool | None = None) -> Frame:
        """The frame exposed at ``t`` [s] (within the recorded vehicle history); ``roi`` defaults to the
        sensor's (False: the whole frame, as a camera delivers it)."""
        R_wc, p_wc = self.camera_pose(t)
        d = self.deck.state(t)
        R_wd, p_wd = euler_to_matrix(np.asarray(d.euler)), np.asarray(d.position)
        R_cd, t_cd = R_wc.T @ R_wd, R_wc.T @ (p_wd - p_wc)
        return render_frame(
            self.board,
            self.intrinsics.K,
            self.cam.resolution,
            R_cd,
            t_cd,
            self.deck_size,
            rng=self.rng,
            pixel_noise=self.cam.pixel_noise,
            blur=self._blur(t, R_wc, p_wc, R_wd, p_wd),
            min_marker_pixels=self.cam.min_marker_pixels,
            roi=self.roi if roi is None else roi,
            noise_bank=self._bank,
            dist=self.intrinsics.dist,
        )

    def frame(self, t: float) -> DeckMeasurement | None:
        """Render, detect and measure the frame exposed at ``t`` [s]; None for a dropout."""
        R_wc, p_wc = self.camera_pose(t)
        d = self.deck.state(t)
        R_wd, p_wd = euler_to_matrix(np.asarray(d.euler)), np.asarray(d.position)
        f = self.render(t)
        self.last_frame = f
        pose = self.detector.detect(f.image, f.offset, f.scale)
        height = float(R_wd[:, 2] @ (p_wc - p_wd))
        truth = np.r_[p_wd, np.asarray(d.euler)]
        m = None if pose is None else deck_measurement(pose, *self.camera_pose(t, seen=True), t)
        self._record(t, height, truth, pose, m, f)
        return m

    def _record(self, t: float, height: float, truth, pose: BoardPose | None, m, f: Frame) -> None:
        """Append the frame's :class:`CameraSample`; the image stays on the latest sample and on the
        milestones of the report's strip (the first frame from the engage on, the first below half its
        height)."""
        if self.samples and not self._milestone(self.samples[-1]):
            self.samples[-1] = dataclasses.replace(self.samples[-1], image=None)
        image = annotated(f, pose)
        if pose is None:
            self.samples.append(CameraSample(t, height, 0, math.nan, math.nan, math.nan, truth, None, image))
            return
        de = np.angle(np.exp(1j * (m.euler - truth[3:])))
        self.samples.append(
            CameraSample(
                t,
                height,
                pose.n_markers,
                float(np.linalg.norm(m.position - truth[:3])),
                float(np.max(np.abs(de))),
                float(np.sqrt(np.trace(m.covariance[:3, :3]))),
                truth,
                np.r_[m.position, m.euler],
                image,
            )
        )

    def _milestone(self, sample: CameraSample) -> bool:
        if sample.t < 0 or sample.image is None:
            return False
        first = next(x for x in self.samples if x.t >= 0)
        if sample is first:
            return True
        mid = next((x for x in self.samples if x.t >= 0 and x.height < 0.5 * first.height), None)
        return sample is mid
