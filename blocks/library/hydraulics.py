"""Hydraulic actuation of the combined wet clutch/brake (MODEL.md section 4).

Four component blocks and a factory composing them:

* :class:`OnOffValve` -- PWM-averaged 3-way high-speed on-off valve (M-5);
* :class:`Chamber` -- oil compressibility in the piston chamber (M-6);
* :class:`Piston` -- piston with seal friction, viscous damping, return spring
  and damped contact with clutch pack C and brake pack B (M-7);
* :class:`SupplyLine` -- fixed-displacement pump, relief valve and the
  compliant supply line (M-8 with E-10 and E-11);
* :func:`hydraulic_unit` -- the four connected, as a :class:`blocks.system.System`.

Conventions (MODEL.md section 0): SI units; **pressures are gauge pressures**
(drain pressure p0 = 0 nominally); the **piston coordinate x_c is positive
toward brake pack B**: x_c = 0 is first contact with clutch pack C (zero pack
load), x_c = h_p first contact with brake pack B; x_c < 0 compresses pack C,
x_c > h_p compresses pack B. Flows are volume flows [m3/s], signed in the
direction named by the port (e.g. ``supply_flow`` > 0 from supply to chamber).
"""
from __future__ import annotations

import math

from ..core import Input, Output, Parameter, ParameterError, State, Block
from ..parameters import nominal_parameters
from . import physics

__all__ = ["OnOffValve", "Chamber", "Piston", "SupplyLine", "hydraulic_unit"]


def _require(block: Block, condition: bool, message: str) -> None:
    """Raise :class:`ParameterError` naming ``block`` when a derived constant is unphysical."""
    if not condition:
        raise ParameterError(f"block '{block.name}' ({type(block).__name__}): {message}")


# ===================================================================== on-off valve
_VALVE_INPUTS = ("duty_cycle", "supply_pressure", "chamber_pressure")


class OnOffValve(Block):
    """PWM-averaged 3-way high-speed on-off valve (MODEL.md 4.1, M-5).

    During the fraction ``duty_cycle`` = tau of each PWM period the chamber is
    connected to the supply line, during 1 - tau to the drain; the flows are
    the period averages::

        Q_in  = tau CdAd sqrt(2/rho) sqrt~(p_s - p_c)        supply -> chamber
        Q_out = (1 - tau) CdAd sqrt(2/rho) sqrt~(p_c - p0)   chamber -> drain
        Q_c   = Q_in - Q_out = K1 tau - K2                   into the chamber

    with the regularised signed root sqrt~(dp) = dp / (dp^2 + Delta p_r^2)^(1/4)
    (:func:`physics.signed_sqrt`), so each flow reverses smoothly with its
    pressure difference. The duty cycle is clipped to [0, 1] (a valve cannot
    be open more than the whole period). All outputs are direct feedthrough
    of all three inputs; the block has no state.
    """

    flow_area = Parameter(key="valve_flow_area")
    oil_density = Parameter(key="oil_density")
    sqrt_regularisation_pressure = Parameter(key="sqrt_regularisation_pressure")
    drain_pressure = Parameter(key="drain_pressure")

    duty_cycle = Input("1", default=0.0, min=0.0, max=1.0,
                       description="PWM duty cycle [1], tau in 0..1 (clipped), 1 = chamber on supply")
    supply_pressure = Input("Pa", description="supply-line gauge pressure [Pa], p_s")
    chamber_pressure = Input("Pa", description="chamber gauge pressure [Pa], p_c")

    supply_flow = Output("m3/s", depends_on=_VALVE_INPUTS,
                         description="mean flow from the supply line into the chamber [m3/s], Q_in")
    drain_flow = Output("m3/s", depends_on=_VALVE_INPUTS,
                        description="mean flow from the chamber to the drain [m3/s], Q_out")
    chamber_flow = Output("m3/s", depends_on=_VALVE_INPUTS,
                          description="net flow into the chamber [m3/s], Q_c = Q_in - Q_out")

    def setup(self):
        self._g = self.flow_area * math.sqrt(2.0 / self.oil_density)
        self._dp_reg = self.sqrt_regularisation_pressure
        self._p0 = self.drain_pressure

    def outputs(self, t, x, u):
        tau, p_s, p_c = u
        tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
        g, r = self._g, self._dp_reg
        q_in = tau * g * physics.signed_sqrt(p_s - p_c, r)
        q_out = (1.0 - tau) * g * physics.signed_sqrt(p_c - self._p0, r)
        return (q_in, q_out, q_in - q_out)

    def coefficients(self, supply_pressure: float, chamber_pressure: float) -> tuple[float, float]:
        """(K1, K2) [m3/s] of M-5 at the given pressures: Q_c = K1 tau - K2."""
        return physics.valve_coefficients(supply_pressure, chamber_pressure, self._p0,
                                          self.flow_area, self.oil_density, self._dp_reg)


# ========================================================================= chamber
class _ChamberState(Block):
    """The state of :class:`Chamber`, declared on a base class so that the
    output of the same name can be declared on the subclass (states and ports
    are separate tables in :class:`Block`, but one class attribute holds one)."""

    pressure = State("Pa", start=0.0, abs_tol=1.0, description="chamber gauge pressure [Pa], p_c")


class Chamber(_ChamberState):
    """Oil compressibility in the piston chamber (MODEL.md 4.2, M-6)::

        dp_c/dt = beta_e / (V0 + A_c x_c) * (Q_c - A_c dx_c/dt),   A_c = pi (R2c^2 - R1c^2)

    ``flow`` Q_c > 0 fills the chamber; the piston moving toward +x (pack B)
    enlarges the chamber. The chamber volume V0 + A_c x_c must stay positive
    (it does for any x_c > -V0/A_c = -3.5 mm nominally).
    """

    piston_inner_radius = Parameter(key="piston_inner_radius")
    piston_outer_radius = Parameter(key="piston_outer_radius")
    dead_volume = Parameter(key="dead_volume")
    bulk_modulus = Parameter(key="bulk_modulus")

    flow = Input("m3/s", description="net oil flow into the chamber [m3/s], Q_c")
    piston_position = Input("m", description="piston position, + toward pack B [m], x_c")
    piston_velocity = Input("m/s", description="piston velocity, + toward pack B [m/s], dx_c/dt")

    pressure = Output("Pa", description="chamber gauge pressure [Pa], p_c (the state)")

    def setup(self):
        _require(self, self.piston_outer_radius > self.piston_inner_radius,
                 "piston_outer_radius must exceed piston_inner_radius")
        self._A_c = physics.annular_area(self.piston_inner_radius, self.piston_outer_radius)
        self._V0 = self.dead_volume
        self._beta = self.bulk_modulus

    def outputs(self, t, x, u):
        return (x[0],)

    def derivatives(self, t, x, u):
        q, x_c, v = u
        a = self._A_c
        return (self._beta / (self._V0 + a * x_c) * (q - a * v),)


# ========================================================================== piston
class _PistonStates(Block):
    """The states of :class:`Piston` (see :class:`_ChamberState` for why a base class)."""

    position = State("m", abs_tol=1e-11, description="piston position, + toward pack B [m], x_c")
    velocity = State("m/s", abs_tol=1e-9, description="piston velocity, + toward pack B [m/s], dx_c/dt")


class Piston(_PistonStates):
    """Clutch/brake piston (MODEL.md 4.3, M-7), x_c positive toward brake pack B::

        m_c d2x_c/dt2 = p_c A_b - c_c dx_c/dt - k_c (x_c0 + x_c) + F_C - F_B
        A_b = A_c - 2 pi mu_seal b_c (R1c + R2c)      (pressure-proportional seal friction)
        F_C = max(0, k_non (-x_c) + c_non min(1, -x_c/delta_c) (-dx_c/dt))   in contact with C (x_c < 0)
        F_B = max(0, k_non (x_c - h_p) + c_non min(1, (x_c - h_p)/delta_c) dx_c/dt)   in contact with B
        c_non = 2 zeta_non sqrt(k_non m_c)

    F_C >= 0 is the reaction of clutch pack C (acts toward +x, it is the clutch
    normal force), F_B >= 0 that of brake pack B (acts toward -x, the brake
    normal force). The contact damping is ramped in over delta_c so the force
    is continuous at first contact.

    Contact modes ``self.memory["contact"]`` in {"C", "free", "B"} are switched
    by two state events, so the solver never integrates across a contact
    switch: ``pack_C`` (x_c falling to 0 in "free": touch-down on C; x_c rising
    to 0 in "C": lift-off) and ``pack_B`` (x_c rising to h_p in "free":
    touch-down on B; x_c falling to h_p in "B": lift-off). The force law of a
    mode is used, continued smoothly, on both sides of its switching surface
    until the event is located (the free mode has no pack force even at a
    slight overshoot). Within a contact mode two kinks of M-7 remain: the end
    of the damping ramp (penetration delta_c) and the max(0, .) that stops a
    separating pack from pulling; they are continuous in force and the stiff
    solver steps over them.

    The initial state is the rest equilibrium on pack C at p_c = 0:
    x_c = -k_c x_c0 / (k_non + k_c) (-0.252 um nominally), dx_c/dt = 0.
    The seal friction always reduces the effective area (E-18): valid for the
    downshift, where the piston only moves toward +x or rests.
    """

    piston_inner_radius = Parameter(key="piston_inner_radius")
    piston_outer_radius = Parameter(key="piston_outer_radius")
    seal_friction_coefficient = Parameter(key="seal_friction_coefficient")
    seal_width = Parameter(key="seal_width")
    piston_mass = Parameter(key="piston_mass")
    piston_damping = Parameter(key="piston_damping")
    return_spring_stiffness = Parameter(key="return_spring_stiffness")
    return_spring_preload = Parameter(key="return_spring_preload")
    free_travel = Parameter(key="free_travel")
    pack_stiffness = Parameter(key="pack_stiffness")
    pack_damping_ratio = Parameter(key="pack_damping_ratio")
    pack_damping_ramp = Parameter(key="pack_damping_ramp")

    chamber_pressure = Input("Pa", description="chamber gauge pressure [Pa], p_c")

    position = Output("m", description="piston position, + toward pack B [m], x_c (the state)")
    velocity = Output("m/s", description="piston velocity, + toward pack B [m/s], dx_c/dt (the state)")
    clutch_normal_force = Output("N", min=0.0,
                                 description="reaction of clutch pack C on the piston, >= 0, acts toward +x [N], F_C")
    brake_normal_force = Output("N", min=0.0,
                                description="reaction of brake pack B on the piston, >= 0, acts toward -x [N], F_B")

    events = ("pack_C", "pack_B")

    def setup(self):
        r1, r2 = self.piston_inner_radius, self.piston_outer_radius
        _require(self, r2 > r1, "piston_outer_radius must exceed piston_inner_radius")
        self._A_c = physics.annular_area(r1, r2)
        self._A_b = physics.pressure_area(r1, r2, self.seal_friction_coefficient, self.seal_width)
        _require(self, self._A_b > 0.0,
                 f"seal friction leaves no pressure area (A_b = {self._A_b:g} m2 <= 0)")
        self._m = self.piston_mass
        self._c = self.piston_damping
        self._k = self.return_spring_stiffness
        self._x0 = self.return_spring_preload
        self._h = self.free_travel
        self._k_non = self.pack_stiffness
        self._c_non = 2.0 * self.pack_damping_ratio * math.sqrt(self.pack_stiffness * self.piston_mass)
        self._delta = self.pack_damping_ramp
        self._x_rest = -self._k * self._x0 / (self._k_non + self._k)

    # -------------------------------------------------------------- derived values
    @property
    def piston_area(self) -> float:
        """A_c [m2]."""
        return self._A_c

    @property
    def pressure_area(self) -> float:
        """A_b [m2] (piston area net of the seal friction)."""
        return self._A_b

    @property
    def contact_damping(self) -> float:
        """c_non [N.s/m]."""
        return self._c_non

    @property
    def rest_position(self) -> float:
        """x_c,min [m]: rest equilibrium on pack C at p_c = 0."""
        return self._x_rest

    @staticmethod
    def _mode_of(x_c: float, h_p: float) -> str:
        # resting exactly at x_c = 0 (no preload) counts as touching pack C
        return "C" if x_c <= 0.0 else ("B" if x_c > h_p else "free")

    # -------------------------------------------------------------------- behaviour
    def initial_state(self):
        return [self._x_rest, 0.0]

    def initial_memory(self):
        return {"contact": self._mode_of(self._x_rest, self._h)}

    def _pack_forces(self, x_c: float, v: float) -> tuple[float, float]:
        mode = self.memory["contact"]
        if mode == "C":
            pen = -x_c
            ramp = pen / self._delta
            if ramp > 1.0:
                ramp = 1.0
            f = self._k_non * pen - self._c_non * ramp * v
            return (f if f > 0.0 else 0.0), 0.0
        if mode == "B":
            pen = x_c - self._h
            ramp = pen / self._delta
            if ramp > 1.0:
                ramp = 1.0
            f = self._k_non * pen + self._c_non * ramp * v
            return 0.0, (f if f > 0.0 else 0.0)
        return 0.0, 0.0

    def outputs(self, t, x, u):
        x_c, v = x[0], x[1]
        f_c, f_b = self._pack_forces(x_c, v)
        return (x_c, v, f_c, f_b)

    def derivatives(self, t, x, u):
        x_c, v = x[0], x[1]
        f_c, f_b = self._pack_forces(x_c, v)
        force = u[0] * self._A_b - self._c * v - self._k * (self._x0 + x_c) + f_c - f_b
        return (v, force / self._m)

    #: lift-off hysteresis [m]: a pack is left only once the piston is this far off it,
    #: so that a grazing touch-down (indicator exactly 0 after the switch) cannot make
    #: the oil-column ripple fire lift-off and touch-down events endlessly at one instant.
    #: Within the band the contact law's max(0, .) already gives zero force.
    LIFT_OFF_HYSTERESIS = 1.0e-10

    def event_indicators(self, t, x, u):
        x_c = x[0]
        mode = self.memory["contact"]
        eps = self.LIFT_OFF_HYSTERESIS
        g_c = eps - x_c if mode == "C" else x_c
        g_b = x_c - self._h + eps if mode == "B" else self._h - x_c
        return (g_c, g_b)

    def on_event(self, t, x, u, event):
        mode = self.memory["contact"]
        if event == "pack_C":
            self.memory["contact"] = "free" if mode == "C" else "C"
        elif event == "pack_B":
            self.memory["contact"] = "free" if mode == "B" else "B"
        return None


# ===================================================================== supply line
class _SupplyState(Block):
    """The state of :class:`SupplyLine` (see :class:`_ChamberState`)."""

    pressure = State("Pa", start=2.0e6, abs_tol=1.0, description="supply-line gauge pressure [Pa], p_s")


class SupplyLine(_SupplyState):
    """Pump, relief valve and compliant supply line (MODEL.md 4.4, M-8, E-10, E-11)::

        dp_s/dt = beta_e / V_y * (Q_p - Q_in - Q_s)
        Q_p = n_p V_p xi
        Q_s = K_s (p_s - p_k)+ sqrt(2/rho) sqrt~(p_s - p0),   K_s = C_ds pi^2 d_s^3 sin(alpha_s) / (4 k_s)

    Only the supply-side valve flow Q_in (``supply_flow``, > 0 leaving the
    line toward the chamber) is drawn from the line (E-10). (p_s - p_k)+ is
    smoothed by a softplus of width ``relief_smoothing_pressure``
    (:func:`physics.softplus`); sqrt~ is the regularised signed root. The
    poppet lift is (p_s - p_k)(pi d_s^2/4)/k_s and the flow area
    pi d_s lift sin(alpha_s).

    The initial state is the steady pressure with the valve closed: the root
    of Q_s(p_s) = Q_p (1.999996 MPa nominally), found once in
    :meth:`initial_state`. Outputs depend on the state only.
    """

    bulk_modulus = Parameter(key="bulk_modulus")
    supply_volume = Parameter(key="supply_volume")
    pump_speed = Parameter(key="pump_speed")
    pump_displacement = Parameter(key="pump_displacement")
    pump_volumetric_efficiency = Parameter(key="pump_volumetric_efficiency")
    relief_cracking_pressure = Parameter(key="relief_cracking_pressure")
    relief_discharge_coefficient = Parameter(key="relief_discharge_coefficient")
    relief_seat_diameter = Parameter(key="relief_seat_diameter")
    relief_cone_half_angle = Parameter(key="relief_cone_half_angle")
    relief_spring_stiffness = Parameter(key="relief_spring_stiffness")
    relief_smoothing_pressure = Parameter(key="relief_smoothing_pressure")
    oil_density = Parameter(key="oil_density")
    sqrt_regularisation_pressure = Parameter(key="sqrt_regularisation_pressure")
    drain_pressure = Parameter(key="drain_pressure")

    supply_flow = Input("m3/s", description="flow drawn by the on-off valve toward the chamber [m3/s], Q_in")

    pressure = Output("Pa", description="supply-line gauge pressure [Pa], p_s (the state)")
    relief_flow = Output("m3/s", description="flow through the relief valve to the drain [m3/s], Q_s")
    pump_flow = Output("m3/s", description="pump delivery [m3/s], Q_p = n_p V_p xi")

    def setup(self):
        # pump_speed is in rev/s and pump_displacement in m3/rev: their product is m3/s
        # (the factors 2 pi of the unit 'rev' cancel), so the SI values multiply directly.
        self._Q_p = (self.pump_speed * self.pump_displacement) * self.pump_volumetric_efficiency
        self._K_s = (self.relief_discharge_coefficient * math.pi**2 * self.relief_seat_diameter**3
                     * math.sin(self.relief_cone_half_angle) / (4.0 * self.relief_spring_stiffness))
        self._c_s = self._K_s * math.sqrt(2.0 / self.oil_density)
        self._p_k = self.relief_cracking_pressure
        self._w = self.relief_smoothing_pressure
        self._dp_reg = self.sqrt_regularisation_pressure
        self._p0 = self.drain_pressure
        self._gain = self.bulk_modulus / self.supply_volume

    @property
    def relief_coefficient(self) -> float:
        """K_s [m2/Pa]."""
        return self._K_s

    @property
    def pump_delivery(self) -> float:
        """Q_p [m3/s]."""
        return self._Q_p

    def relief_flow_at(self, p_s: float) -> float:
        """Q_s(p_s) [m3/s]."""
        return (self._c_s * physics.softplus(p_s - self._p_k, self._w)
                * physics.signed_sqrt(p_s - self._p0, self._dp_reg))

    def steady_pressure(self, valve_flow: float = 0.0) -> float:
        """The p_s [Pa] at which the relief valve passes Q_p - ``valve_flow``.

        Q_s is increasing in p_s and zero at p_s = p0; for a zero (or negative)
        net flow the answer is p0."""
        from scipy.optimize import brentq

        q = self._Q_p - valve_flow
        if q <= 0.0:
            return self._p0
        lo = self._p0
        hi = max(self._p_k, self._p0) + 10.0 * self._w + 1.0
        while self.relief_flow_at(hi) < q:
            hi = lo + 2.0 * (hi - lo)
            if hi > 1e15:
                raise ParameterError(f"block '{self.name}' ({type(self).__name__}): the relief valve "
                                     f"cannot pass the pump flow {q:g} m3/s at any pressure")
        return brentq(lambda p: self.relief_flow_at(p) - q, lo, hi, xtol=1e-9, maxiter=200)

    def initial_state(self):
        return [self.steady_pressure(0.0)]

    def outputs(self, t, x, u):
        p_s = x[0]
        return (p_s, self.relief_flow_at(p_s), self._Q_p)

    def derivatives(self, t, x, u):
        return (self._gain * (self._Q_p - u[0] - self.relief_flow_at(x[0])),)


# ====================================================================== the unit
def hydraulic_unit(name: str = "hydraulics", parameters=None):
    """The hydraulic unit of MODEL.md section 4 as a :class:`blocks.system.System`.

    Children ``valve`` (:class:`OnOffValve`), ``chamber`` (:class:`Chamber`),
    ``piston`` (:class:`Piston`) and ``supply`` (:class:`SupplyLine`), all
    parametrised from ``parameters`` (a mapping by nominal key; default: the
    nominal set of MODEL.md section 10).

    Exposed input: ``duty_cycle`` [1]. Exposed outputs: ``chamber_pressure``
    [Pa], ``supply_pressure`` [Pa], ``piston_position`` [m],
    ``piston_velocity`` [m/s], ``clutch_normal_force`` [N],
    ``brake_normal_force`` [N] (gauge pressures, x_c positive toward pack B).
    No exposed output depends directly on the input.
    """
    from ..system import System

    p = nominal_parameters() if parameters is None else dict(parameters)
    valve = OnOffValve("valve", p)
    chamber = Chamber("chamber", p)
    piston = Piston("piston", p)
    supply = SupplyLine("supply", p)
    connections = [
        ("supply.pressure", "valve.supply_pressure"),
        ("chamber.pressure", "valve.chamber_pressure"),
        ("valve.chamber_flow", "chamber.flow"),
        ("piston.position", "chamber.piston_position"),
        ("piston.velocity", "chamber.piston_velocity"),
        ("chamber.pressure", "piston.chamber_pressure"),
        ("valve.supply_flow", "supply.supply_flow"),
    ]
    return System(
        name,
        [valve, chamber, piston, supply],
        connections,
        inputs={"duty_cycle": "valve.duty_cycle"},
        outputs={
            "chamber_pressure": "chamber.pressure",
            "supply_pressure": "supply.pressure",
            "piston_position": "piston.position",
            "piston_velocity": "piston.velocity",
            "clutch_normal_force": "piston.clutch_normal_force",
            "brake_normal_force": "piston.brake_normal_force",
        },
    )
