"""A heated thermal mass: a first-order plant, written as a plain pythonfmu slave.

    C dT/dt = P - (T - T_amb) / R

with heat capacity C, thermal resistance R to the ambient at T_amb, heater power P (the
input) and temperature T (the output). Over one communication step [t, t + h] with P
held constant the model is solved exactly:

    T(t + h) = T_inf + (T(t) - T_inf) exp(-h / (R C)),   T_inf = T_amb + R P.

As y' = f + b0 u with y = T and u = P: b0 = 1 / C, and f = -(T - T_amb) / (R C).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

#: the unit of each Real variable (pythonfmu 0.7's Real has no unit; cosim build reads this)
UNITS = {"C": "J/K", "R": "K/W", "T_amb": "K", "T0": "K", "P": "W", "T": "K"}


class ThermalPlant(Fmi2Slave):
    author = "adrc-cosim docs"
    description = "Heated thermal mass C dT/dt = P - (T - T_amb)/R, exact over each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.C = 200.0
        self.R = 0.5
        self.T_amb = 293.15
        self.T0 = 293.15
        self.P = 0.0
        self.T = 293.15
        fixed = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        self.register_variable(Real("C", description="heat capacity", **fixed))
        self.register_variable(Real("R", description="thermal resistance to the ambient", **fixed))
        self.register_variable(Real("T_amb", description="ambient temperature", **fixed))
        self.register_variable(Real("T0", description="initial temperature", **fixed))
        self.register_variable(Real("P", description="heater power", causality=Fmi2Causality.input))
        self.register_variable(Real("T", description="temperature of the mass",
                                    causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        self.T = self.T0

    def do_step(self, current_time, step_size):
        t_inf = self.T_amb + self.R * self.P
        self.T = t_inf + (self.T - t_inf) * math.exp(-step_size / (self.R * self.C))
        return True
