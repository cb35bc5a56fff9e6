"""AgvGuidance: outer kinematic loop of the AGV cascade (paper A, eqs. 3-14).

e_X = X_d - X, e_Y = Y_d - Y; u1 = X_d_dot + k1 e_X, u2 = Y_d_dot + k2 e_Y;
theta_d = atan2(u2, u1), unwrapped to within pi of the previous set point (the first one
against the measured heading); V_d = sqrt(u1^2 + u2^2); k1 = k2 = 0.5 (the paper's).
Target trajectory (the paper does not give its own): trajectory = 0, a figure eight
(lemniscate of Gerono) X_d = X_c + A sin(W t), Y_d = Y_c + (A/2) sin(2 W t); trajectory = 1,
a circle X_d = X_c + A cos(W t + phase), Y_d = Y_c + A sin(W t + phase); W = 2 pi/period.
Equations and reasons: controllers_fmu/adrc/agv_guidance.py.
"""

from pythonfmu.default_experiment import DefaultExperiment

from controllers_fmu.adrc.agv_guidance import TRAJECTORIES, CircleTrajectory, FigureEightTrajectory, KinematicGuidance
from controllers_fmu.slavekit import INPUT, OUTPUT, PARAMETER, ModelSlave, choose, scalar

#: build options: the whole internal state is saved (FMI get/set/serialize FMU state)
FMU_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

OUTPUTS = (
    ("theta_d", "heading set point theta_d (unwrapped) [rad]"),
    ("V_d", "speed set point V_d [m/s]"),
    ("X_d", "target position X_d at the sample time [m]"),
    ("Y_d", "target position Y_d at the sample time [m]"),
    ("e_X", "tracking error e_X = X_d - X [m]"),
    ("e_Y", "tracking error e_Y = Y_d - Y [m]"),
    ("e_pos", "position error sqrt(e_X^2 + e_Y^2) [m]"),
)


class AgvGuidance(ModelSlave):
    """Kinematic guidance law and target trajectory (paper A)."""

    author = "adrc-cosim"
    description = "Paper A: AGV outer loop, theta_d = atan2(u2, u1), V_d = |u|, figure-eight or circle target"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    VARIABLES = (
        scalar("k1", 0.5, "error gain k1 [1/s]", PARAMETER),
        scalar("k2", 0.5, "error gain k2 [1/s]", PARAMETER),
        scalar("trajectory", 0, "target: 0 figure eight, 1 circle", PARAMETER),
        scalar("amplitude", 2.0, "figure-eight half width A or circle radius [m]", PARAMETER),
        scalar("period", 60.0, "duration of one lap [s]", PARAMETER),
        scalar("X_c", 0.0, "centre X_c of the target [m]", PARAMETER),
        scalar("Y_c", 0.0, "centre Y_c of the target [m]", PARAMETER),
        scalar("phase", 0.0, "start angle on the circle (circle only) [rad]", PARAMETER),
        scalar("X", 0.0, "measured position X [m]", INPUT),
        scalar("Y", 0.0, "measured position Y [m]", INPUT),
        scalar("theta", 0.0, "measured heading theta [rad]", INPUT),
        *(scalar(name, 0.0, desc, OUTPUT) for name, desc in OUTPUTS),
    )

    def make_model(self):
        kind = choose("trajectory", self.trajectory, [TRAJECTORIES[k] for k in sorted(TRAJECTORIES)],
                      labels=("figure eight", "circle"))
        centre = (self.X_c, self.Y_c)
        if kind is FigureEightTrajectory:
            traj = FigureEightTrajectory(amplitude=self.amplitude, period=self.period, center=centre)
        else:
            traj = CircleTrajectory(radius=self.amplitude, period=self.period, center=centre, phase=self.phase)
        return KinematicGuidance(trajectory=traj, k1=self.k1, k2=self.k2)

    def advance(self, current_time, step_size):
        g = self.model
        g.step(current_time, self.X, self.Y, self.theta)
        for name, _ in OUTPUTS:
            setattr(self, name, getattr(g, name))
