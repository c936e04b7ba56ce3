"""The paper's simulation experiments (Sec. V) as named scenarios.

Choices the paper leaves open (the postures, the circle's centre, gravity), recorded here:
  * six-joint posture Q0_SIX = (90, -90, -45, 90, -90, 45) deg: a zigzag (absolute link angles
    90, 0, -45, 45, -45, 0 deg) with the two elbows that matter for J_c at right angles
    (det J_c with the virtual end-point at the middle of link 3 ~ sin q2 sin q5 = 1).  Its
    smallest singular value of J_c, 0.147, is near the best a random search over postures found
    (0.173), and stays above 0.14 along the 2-s runs: a 60/-30-deg curl we tried first had 0.058
    and drove q5 through zero within 0.1 s;
  * the experiments run in the horizontal plane (no gravity), no joint friction;
  * circle (Fig. 10): centre CIRCLE_CENTER_M = (0.35, 0.45) m, r = 0.25 m; the end-effector
    starts at phi = 0, i.e. at (0.60, 0.45) m, with link 3 pointing along +x, so joint 3 (the
    virtual end-point) starts at (0.20, 0.45) m.  Holding joint 3 at y = 0.45 m while the tip
    goes round keeps |tip_y - 0.45| <= 0.25 m < L3 = 0.4 m, and joint 3 then stays between
    0.45 m and 0.54 m from the base (the two-link reach is 0.8 m): feasible all the way round.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .arm import Arm
from .controller import CONVENTIONAL, FIRST, SECOND, ControllerConfig, PointTarget
from .tasks import CARTESIAN, POLAR, Impedance, PolarQuintic, TaskPoint

# Sec. V: the same target for the end-effector and the virtual end-point (x, y, phi).
SIX_M = (0.4, 0.25, 0.4)  # [kg, kg, kg m^2]
SIX_B = (2.0, 2.5, 4.0)  # [N/(m/s), N/(m/s), Nm/(rad/s)]
SIX_K = (10.0, 100.0, 10.0)  # [N/m, N/m, Nm/rad]
F_E_STEP = (-2.0, -2.0, 2.0)  # end-effector step force from t = 0 [N, N, Nm]
F_V_STEP = (-2.0, 2.0, 2.0)  # virtual end-point step force from t = 0 [N, N, Nm]
D_DISSIP_NMS = 10.0  # d of (51), (52) [Nm/(rad/s)]
LINK_LENGTH_M = 0.4  # Table I
Q0_SIX = tuple(float(a) for a in np.deg2rad([90.0, -90.0, -45.0, 90.0, -90.0, 45.0]))

# Fig. 10-12: polar end-effector target (phi, r) and world-frame joint-3 target (x, y).
CIRCLE_M = (13.5e-3, 0.2)  # [kg m^2, kg]
CIRCLE_B = (1.25, 20.0)  # [Nm/(rad/s), N/(m/s)]
CIRCLE_K = (31.25, 500.0)  # [Nm/rad, N/m]
CIRCLE_VP_M = (0.0, 0.2)  # [kg]: x free
CIRCLE_VP_B = (0.0, 20.0)  # [N/(m/s)]
CIRCLE_VP_K = (0.0, 500.0)  # [N/m]
CIRCLE_R_M = 0.25
CIRCLE_TF_S = 2.0
CIRCLE_CENTER_M = (0.35, 0.45)

DEFAULT_DURATION_S = 2.0
CRITERIA_WINDOW_S = 2.0  # the acceptance criteria look at the paper's 2-s window
BOUNDED_DURATION_S = 10.0


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    law: str
    arm: Arm
    q0: tuple[float, ...]
    end_effector: PointTarget
    virtual_points: tuple[PointTarget, ...]
    F_e: tuple[float, ...]
    F_v: tuple[float, ...]
    d_Nms: float = D_DISSIP_NMS
    center_m: tuple[float, float] | None = None
    duration_s: float = DEFAULT_DURATION_S
    # A scenario file's own settings (scenario_file.py; None: the command's default). Not
    # compared: W is an array.
    rate_hz: float | None = None  # control rate [Hz]
    W: np.ndarray | None = field(default=None, compare=False)  # weight of (22); None = I
    tau_max_Nm: tuple[float, ...] | None = None  # firmware torque limits per joint
    slew_max_Nm_per_s: tuple[float, ...] | None = None  # firmware slew-rate limits per joint
    timeout_periods: int | None = None  # hil: the state timeout
    saturation_steps: int | None = None  # hil: saturated steps in a row -> safe mode
    plausible_accel_radps2: float | None = None  # hil: the plausibility rule's |qdd| bound [rad/s^2]
    plausible_angle_tol_rad: float | None = None  # hil: its angle tolerance [rad]

    def controller_config(self, rate_hz: float, discrete: bool = True) -> ControllerConfig:
        return ControllerConfig(law=self.law, end_effector=self.end_effector,
                                virtual_points=self.virtual_points, d_Nms=self.d_Nms, W=self.W,
                                rate_hz=rate_hz, discrete=discrete)


def _six(name: str, law: str, vp_link: int, title: str) -> Scenario:
    imp = Impedance.diag(SIX_M, SIX_B, SIX_K)
    ee = PointTarget(TaskPoint(link=6, s_m=LINK_LENGTH_M, dim=3), imp)
    vp = PointTarget(TaskPoint(link=vp_link, s_m=LINK_LENGTH_M / 2, dim=3), imp)
    return Scenario(name=name, title=title, law=law, arm=Arm.table1(6), q0=Q0_SIX,
                    end_effector=ee, virtual_points=(vp,), F_e=F_E_STEP, F_v=F_V_STEP)


def circle_start_posture() -> tuple[float, ...]:
    """Joint 3 at (cx - L3, cy), link 3 along +x, elbow bent (q2 < 0)."""
    cx, cy = CIRCLE_CENTER_M
    L = LINK_LENGTH_M
    tip = np.array([cx + CIRCLE_R_M, cy])
    j3 = tip - np.array([L, 0.0])
    D2 = float(j3 @ j3)
    q2 = -np.arccos((D2 - 2 * L * L) / (2 * L * L))
    q1 = np.arctan2(j3[1], j3[0]) - np.arctan2(L * np.sin(q2), L + L * np.cos(q2))
    q3 = 0.0 - q1 - q2
    return (float(q1), float(q2), float(q3))


def _circle(name: str, law: str, title: str) -> Scenario:
    ee = PointTarget(TaskPoint(link=3, s_m=LINK_LENGTH_M, dim=2, coords=POLAR, center_m=CIRCLE_CENTER_M),
                     Impedance.diag(CIRCLE_M, CIRCLE_B, CIRCLE_K),
                     PolarQuintic(CIRCLE_R_M, CIRCLE_TF_S))
    # The virtual end-point "on the third joint" is the far end of link 2.
    vp = PointTarget(TaskPoint(link=2, s_m=LINK_LENGTH_M, dim=2, coords=CARTESIAN),
                     Impedance.diag(CIRCLE_VP_M, CIRCLE_VP_B, CIRCLE_VP_K))
    return Scenario(name=name, title=title, law=law, arm=Arm.table1(3), q0=circle_start_posture(),
                    end_effector=ee, virtual_points=(vp,), F_e=(0.0, 0.0), F_v=(0.0, 0.0),
                    center_m=CIRCLE_CENTER_M)


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    _six("fig5", CONVENTIONAL, 3, "Fig. 5: conventional impedance control, middle of link 3 observed"),
    _six("fig6", FIRST, 3, "Fig. 6: MPIC first approach, virtual end-point at the middle of link 3"),
    _six("fig7", SECOND, 3, "Fig. 7: MPIC second approach, virtual end-point at the middle of link 3"),
    _six("fig8", FIRST, 4, "Fig. 8: MPIC first approach, virtual end-point at the middle of link 4 (singular)"),
    _six("fig9", SECOND, 4, "Fig. 9: MPIC second approach, virtual end-point at the middle of link 4 (singular)"),
    _circle("fig11", CONVENTIONAL, "Fig. 11: conventional impedance control on the circle, joint 3 observed"),
    _circle("fig12", SECOND, "Fig. 12: MPIC second approach on the circle, joint 3 held in y"),
)}


# Scenarios judged against another scenario's run of the same engine: fig9's (50) residual
# against fig5's at the same point, fig12's joint-3 y deviation against fig11's.
BASELINES: dict[str, str] = {"fig9": "fig5", "fig12": "fig11"}


def baseline(name: str) -> str | None:
    """The scenario whose run `name` is judged against, or None."""
    return BASELINES.get(name)


def is_file(name: str) -> bool:
    """True if name is a scenario file's path (scenario_file.py) rather than a paper scenario."""
    return name.endswith(".json")


def get(name: str) -> Scenario:
    """A paper scenario by name, or the scenario of a file (a path ending in .json)."""
    if is_file(name):
        from . import scenario_file
        return scenario_file.load(name)
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of: {', '.join(SCENARIOS)}, "
                         "or a scenario file (.json)") from None
