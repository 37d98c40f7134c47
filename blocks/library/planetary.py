"""Planetary gear set with friction clutch C and brake B: the stick/slip machinery (MODEL.md 2, 3.1, 5).

Shared by both gearset blocks of :mod:`blocks.library.gearset` (the rigid
monolithic :class:`~blocks.library.gearset.Driveline` and the co-simulation
:class:`~blocks.library.gearset.Gearset`).

Kinematics (M-1, M-2), generalised coordinates (theta_t, theta_o) = (sun =
motor, carrier = output)::

    omega_r = a11 omega_t + a12 omega_o        a11 = -1/k,      a12 = (k+1)/k
    omega_p = a21 omega_t + a22 omega_o        a21 = -2/(k-1),  a22 = (k+1)/(k-1)

Constraint rows (MODEL.md 3): the clutch slip is s_cl = G_cl . omega with
G_cl = [1 - a11, -a12] = [a12, -a12] (so s_cl = a12 (omega_t - omega_o)), the
brake slip is s_br = G_br . omega = omega_r with G_br = [a11, a12]. The
generalised forces are Q = [T_m, -T_fo] - T_cl G_cl^T - T_br G_br^T.

Sign conventions (MODEL.md 0): every speed is positive in the forward driving
direction. T_cl [N.m] is positive when it resists positive clutch slip
omega_t - omega_r (the clutch applies -T_cl to the sun side, +T_cl to the
ring); T_br [N.m] is positive when it resists positive ring speed (the brake
applies -T_br to the ring). While an element slips, T = cap * dir; while it is
locked, T is the constraint (reaction) torque and may have either sign.

Hybrid state machine (MODEL.md 3.1), kept in ``block.memory``: ``"clutch"`` and
``"brake"`` are each ``LOCKED`` (0) or the slip direction +1 / -1 of a SLIPPING
element. Four state events, in this order:

* ``clutch_zero_slip`` / ``brake_zero_slip`` (active while SLIPPING(dir)):
  indicator dir * s + slip_event_offset. At the crossing the locked constraint
  torque T_req is computed; if |T_req| < cap the element LOCKS (the block
  projects its velocities onto the constraint), otherwise dir is reversed.
* ``clutch_breakaway`` / ``brake_breakaway`` (active while LOCKED): indicator
  cap - |T_req|; at the crossing the element SLIPS with dir = sign(T_req).

Inactive indicators are 1.0. Both elements locked is a tie-up (it cannot occur
in a downshift) and raises :class:`blocks.core.BlockError` naming the block.

The small positive ``slip_event_offset`` (default 1e-10 rad/s, far below the
1e-8 rad/s speed tolerance) keeps the zero-slip indicator strictly positive
right after a breakaway or a direction reversal, where the slip is exactly
zero: a solver that restarts on an indicator equal to 0 and sees it dip below
(rounding) would otherwise report a spurious event at once. The crossing is
then located at dir * s = -offset, i.e. just past zero slip, and the lock
projection removes that residual slip.

Capacities (M-9): cap_cl = mu z_cl R_e F_C, cap_br = mu z_br R_e F_B with the
uniform-pressure effective radius R_e and the pack normal forces F_C, F_B [N]
(negative normal forces are clamped to 0: a pack cannot pull).

Everything here runs in the hot path and uses plain floats and ``math``.
"""
from __future__ import annotations

from ..core import Block, BlockError, Input, Parameter, ParameterError
from . import physics

__all__ = ["LOCKED", "CLUTCH", "BRAKE", "friction_capacity", "solve_2x2", "kkt_solve",
           "tie_up_torques", "mode_label", "PlanetaryFrictionBlock"]

#: memory value of a LOCKED element (a SLIPPING element stores its direction +1 or -1)
LOCKED = 0
CLUTCH = "clutch"
BRAKE = "brake"


def friction_capacity(gain: float, normal_force: float) -> float:
    """Torque capacity cap = gain * F_N [N.m] (M-9), with gain = mu z R_e [m] and F_N [N];
    a negative normal force (no pack contact) gives 0."""
    return gain * normal_force if normal_force > 0.0 else 0.0


def solve_2x2(a11: float, a12: float, a21: float, a22: float, b1: float, b2: float) -> tuple[float, float]:
    """Solve [[a11, a12], [a21, a22]] [x1, x2] = [b1, b2] by Cramer's rule (plain floats)."""
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


def kkt_solve(m11: float, m12: float, m22: float, g1: float, g2: float,
              q1: float, q2: float) -> tuple[float, float, float]:
    """Solve the KKT system of one locked element (MODEL.md 3.1)::

        [m11 m12 g1] [w1 ]   [q1]
        [m12 m22 g2] [w2 ] = [q2]
        [g1  g2  0 ] [lam]   [0 ]

    M = [[m11, m12], [m12, m22]] is the (symmetric positive definite) mass
    matrix, G = [g1, g2] the constraint row, q the generalised forces of
    everything but the locked element; lam is the constraint torque. Closed
    form: with n = (g2, -g1) spanning the null space of G and D = n^T M n > 0,
    w = n (n.q)/D (so G.w = 0 holds to rounding, exactly when |g1| = |g2|) and
    lam = (q1 (m22 g1 - m12 g2) + q2 (m11 g2 - m12 g1)) / D."""
    n1, n2 = g2, -g1
    d = m11 * n1 * n1 + 2.0 * m12 * n1 * n2 + m22 * n2 * n2
    s = (n1 * q1 + n2 * q2) / d
    lam = (q1 * (m22 * g1 - m12 * g2) + q2 * (m11 * g2 - m12 * g1)) / d
    return s * n1, s * n2, lam


def tie_up_torques(g_cl: tuple[float, float], g_br: tuple[float, float],
                   q1: float, q2: float) -> tuple[float, float]:
    """Constraint torques (T_cl, T_br) [N.m] with BOTH elements locked (all speeds and
    accelerations zero): T_cl G_cl^T + T_br G_br^T = q, q = [T_m, -T_fo]."""
    return solve_2x2(g_cl[0], g_br[0], g_cl[1], g_br[1], q1, q2)


def mode_label(mode: int) -> str:
    """'LOCKED', 'SLIPPING(+1)' or 'SLIPPING(-1)' for a memory value."""
    return "LOCKED" if mode == LOCKED else f"SLIPPING({int(mode):+d})"


def _require(block: Block, condition: bool, message: str) -> None:
    if not condition:
        raise ParameterError(f"block '{block.name}' ({type(block).__name__}): {message}")


class PlanetaryFrictionBlock(Block):
    """Base of the gearset blocks: planetary parameters, capacities and the stick/slip machine.

    Not used on its own. Subclasses declare their states and outputs (and
    further inputs after the three below, which are always u[0], u[1], u[2])
    and implement:

    * ``_solve(x, u, clutch_mode, brake_mode) -> (wdot_t, wdot_o, T_cl, T_br)``
      [rad/s2, rad/s2, N.m, N.m]: the accelerations and the friction torques in
      the given modes (for a LOCKED element T is its constraint torque);
    * ``_slips(x, u, clutch_mode, brake_mode) -> (s_cl, s_br)`` [rad/s];
    * ``_lock(element, x, u) -> new x``: project the velocities onto the
      constraint of ``element`` (called after its mode became LOCKED);
    * ``_tie_up(element, x, u) -> bool``: with the other element locked,
      would ``element`` lock at zero slip (then the block raises the tie-up
      error) or not (its direction is reversed);
    * optionally ``_breakaway(element, x, u) -> new x or None``.
    """

    # ---------------------------------------------------------------- parameters
    teeth_ratio = Parameter(key="teeth_ratio")
    motor_rotor_inertia = Parameter(key="motor_rotor_inertia")
    sun_inertia = Parameter(key="sun_inertia")
    ring_inertia = Parameter(key="ring_inertia")
    planet_spin_inertia = Parameter(key="planet_spin_inertia")
    planet_mass = Parameter(key="planet_mass")
    carrier_radius = Parameter(key="carrier_radius")
    carrier_inertia = Parameter(key="carrier_inertia")
    friction_coefficient = Parameter(key="friction_coefficient")
    clutch_friction_pairs = Parameter(key="clutch_friction_pairs")
    brake_friction_pairs = Parameter(key="brake_friction_pairs")
    disk_inner_radius = Parameter(key="disk_inner_radius")
    disk_outer_radius = Parameter(key="disk_outer_radius")
    slip_event_offset = Parameter("rad/s", 1e-10, min=0.0, max=1e-3,
                                  description="zero-slip event offset [rad/s]: the zero-slip event fires at "
                                              "dir * slip = -offset (numerical; keeps the indicator "
                                              "positive after breakaway and reversal)")

    # -------------------------------------------------------------- common inputs
    motor_torque = Input("N.m", description="motor torque on the sun shaft [N.m], T_m, positive driving")
    clutch_normal_force = Input("N", min=0.0, description="normal (pack) force on clutch C [N], F_C >= 0")
    brake_normal_force = Input("N", min=0.0, description="normal (pack) force on brake B [N], F_B >= 0")

    events = ("clutch_zero_slip", "clutch_breakaway", "brake_zero_slip", "brake_breakaway")

    # --------------------------------------------------------------------- setup
    def setup(self) -> None:
        k = self.teeth_ratio
        self._k = k
        self._a11, self._a12, self._a21, self._a22 = physics.planetary_coefficients(k)
        #: speed ratio omega_t / omega_o with the clutch locked (2nd gear) and the brake locked (1st gear)
        self._ratio_cl = 1.0
        self._ratio_br = 1.0 + k
        self._g_cl = (self._a12, -self._a12)          # 1 - a11 == a12
        self._g_br = (self._a11, self._a12)
        _require(self, self.disk_outer_radius > self.disk_inner_radius,
                 f"disk_outer_radius {self.disk_outer_radius:g} m must exceed disk_inner_radius "
                 f"{self.disk_inner_radius:g} m")
        r_e = physics.effective_friction_radius(self.disk_inner_radius, self.disk_outer_radius)
        self._r_e = r_e
        self._gain_cl = self.friction_coefficient * self.clutch_friction_pairs * r_e
        self._gain_br = self.friction_coefficient * self.brake_friction_pairs * r_e
        self._slip_offset = self.slip_event_offset

    def _set_mass_matrix(self, J2: float) -> None:
        """Store (J11, J12, J22) of M-4 with the extra output-shaft inertia J2 [kg.m2]."""
        J11, J12, J22 = physics.mass_matrix(self._k, self.motor_rotor_inertia, self.sun_inertia,
                                            self.ring_inertia, self.planet_spin_inertia, self.planet_mass,
                                            self.carrier_radius, self.carrier_inertia, J2)
        det = J11 * J22 - J12 * J12
        _require(self, J11 > 0.0 and det > 0.0,
                 f"the mass matrix is not positive definite (J11 = {J11:g}, det = {det:g} kg2.m4): "
                 f"give the rotating parts inertia")
        self._J11, self._J12, self._J22, self._det = J11, J12, J22, det

    def initial_memory(self):
        """2nd gear: clutch LOCKED, brake SLIPPING(+1) (the ring spins forward, pack B open)."""
        return {CLUTCH: LOCKED, BRAKE: 1}

    # ----------------------------------------------------------------- hot path
    def capacities(self, u) -> tuple[float, float]:
        """(cap_cl, cap_br) [N.m] from the normal-force inputs u[1], u[2] (M-9)."""
        fc = u[1]
        fb = u[2]
        return (self._gain_cl * fc if fc > 0.0 else 0.0,
                self._gain_br * fb if fb > 0.0 else 0.0)

    def _apply_slipping_torques(self, q1, q2, u, mc, mb):
        """Add the torques of the slipping elements to the generalized forces (M-3):
        returns (Q1, Q2, T_cl, T_br), with T = capacity * slip direction for a slipping
        element and 0 for a locked one (its constraint torque comes from the KKT solve)."""
        a12 = self._a12
        fc = u[1]
        fb = u[2]
        T_cl = T_br = 0.0
        if mc != LOCKED:
            T_cl = (self._gain_cl * fc if fc > 0.0 else 0.0) * mc
            q1 -= a12 * T_cl
            q2 += a12 * T_cl
        if mb != LOCKED:
            T_br = (self._gain_br * fb if fb > 0.0 else 0.0) * mb
            q1 -= self._a11 * T_br
            q2 -= a12 * T_br
        return q1, q2, T_cl, T_br

    def _tie_up_error(self, t=None) -> BlockError:
        when = "" if t is None else f" at t = {t:.9g} s"
        return BlockError(f"block '{self.name}' ({type(self).__name__}): tie-up{when}: clutch C and "
                          f"brake B are both locked (the transmission is blocked)")

    def event_indicators(self, t, x, u):
        mc = self.memory[CLUTCH]
        mb = self.memory[BRAKE]
        s_cl, s_br = self._slips(x, u, mc, mb)
        if mc == LOCKED or mb == LOCKED:
            cap_cl, cap_br = self.capacities(u)
            _, _, T_cl, T_br = self._solve(x, u, mc, mb)
        off = self._slip_offset
        if mc == LOCKED:
            c_zero, c_break = 1.0, cap_cl - abs(T_cl)
        else:
            c_zero, c_break = mc * s_cl + off, 1.0
        if mb == LOCKED:
            b_zero, b_break = 1.0, cap_br - abs(T_br)
        else:
            b_zero, b_break = mb * s_br + off, 1.0
        return (c_zero, c_break, b_zero, b_break)

    # ------------------------------------------------------------------ events
    def on_event(self, t, x, u, event):
        element, _, kind = event.partition("_")
        if element not in (CLUTCH, BRAKE):
            return None
        other = BRAKE if element == CLUTCH else CLUTCH
        mode = self.memory[element]
        if kind == "breakaway":
            if mode != LOCKED:
                return None  # stale event: the element already slips
            _, _, T_cl, T_br = self._solve(x, u, self.memory[CLUTCH], self.memory[BRAKE])
            T_req = T_cl if element == CLUTCH else T_br
            self.memory[element] = 1 if T_req >= 0.0 else -1
            return self._breakaway(element, x, u)
        if kind == "zero_slip":
            if mode == LOCKED:
                return None  # stale event: the element is already locked
            if self.memory[other] == LOCKED:
                if self._tie_up(element, x, u):
                    raise self._tie_up_error(t)
                self.memory[element] = -mode
                return None
            trial = (LOCKED, self.memory[BRAKE]) if element == CLUTCH else (self.memory[CLUTCH], LOCKED)
            _, _, T_cl, T_br = self._solve(x, u, *trial)
            T_req = T_cl if element == CLUTCH else T_br
            cap_cl, cap_br = self.capacities(u)
            cap = cap_cl if element == CLUTCH else cap_br
            if abs(T_req) < cap:
                self.memory[element] = LOCKED
                return self._lock(element, x, u)
            self.memory[element] = -mode
            return None
        return None

    # ------------------------------------------------------------ subclass API
    def _solve(self, x, u, clutch_mode, brake_mode):  # pragma: no cover - abstract
        raise NotImplementedError

    def _slips(self, x, u, clutch_mode, brake_mode):  # pragma: no cover - abstract
        raise NotImplementedError

    def _lock(self, element, x, u):  # pragma: no cover - abstract
        raise NotImplementedError

    def _tie_up(self, element, x, u) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def _breakaway(self, element, x, u):
        return None

    # ------------------------------------------------------------- diagnostics
    def modes(self) -> dict[str, str]:
        """The current modes as labels, e.g. {'clutch': 'LOCKED', 'brake': 'SLIPPING(+1)'}."""
        return {CLUTCH: mode_label(self.memory[CLUTCH]), BRAKE: mode_label(self.memory[BRAKE])}
