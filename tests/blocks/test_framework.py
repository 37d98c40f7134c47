"""The block framework against analytic solutions, and its build-time checks."""
import math

import numpy as np
import pytest

from blocks import (Block, CompositionError, Input, Output, Parameter, ParameterError, SampledBlock,
                    State, System, UnitError, parse_unit, simulate)
from blocks.library.sources import constant, step, table
from blocks.parameters import load_parameter_set, with_overrides


class Lag(Block):
    """First-order lag dy/dt = (u - y)/tau."""
    tau = Parameter("s", 0.5, min=1e-6, description="time constant")
    u = Input("m")
    y = Output("m")
    x = State("m", abs_tol=1e-10)

    def outputs(self, t, x, u):
        return (x[0],)

    def derivatives(self, t, x, u):
        return ((u[0] - x[0]) / self.tau,)


class Gain(Block):
    k = Parameter("1", 2.0)
    u = Input("m", default=None)
    y = Output("m", depends_on=("u",))

    def outputs(self, t, x, u):
        return (self.k * u[0],)


class Integrator(Block):
    u = Input("m/s")
    y = Output("m")
    x = State("m", start=1.0, abs_tol=1e-12)

    def outputs(self, t, x, u):
        return (x[0],)

    def derivatives(self, t, x, u):
        return (u[0],)


class DiscreteFeedback(SampledBlock):
    """y_k = -K * u_k, held over one period."""
    gain = Parameter("1/s", 2.0)
    u = Input("m")
    y = Output("m/s")

    def sample(self, t, u):
        self.memory["held_outputs"] = (-self.gain * u[0],)
        self.memory["n_samples"] = self.memory.get("n_samples", 0) + 1


class Ball(Block):
    """A ball falling under gravity and bouncing on the floor (restitution e)."""
    g = Parameter("m/s2", 9.81)
    e = Parameter("1", 0.5, min=0.0, max=1.0)
    height = Output("m")
    h = State("m", start=1.0, abs_tol=1e-12)
    v = State("m/s", start=0.0, abs_tol=1e-12)
    events = ("floor",)

    def outputs(self, t, x, u):
        return (x[0],)

    def derivatives(self, t, x, u):
        return (x[1], -self.g)

    def event_indicators(self, t, x, u):
        # positive while above the floor or moving up
        return (x[0] if x[1] < 0 else 1.0 + x[1],)

    def on_event(self, t, x, u, event):
        self.memory["bounces"] = self.memory.get("bounces", 0) + 1
        return (0.0, -self.e * x[1])


def test_units_parse_and_convert():
    assert parse_unit("N.m").exponents == parse_unit("J").exponents
    f, o = parse_unit("rpm").conversion_to(parse_unit("rad/s"))
    assert f == pytest.approx(2 * math.pi / 60) and o == 0.0
    f, _ = parse_unit("km/h").conversion_to(parse_unit("m/s"))
    assert f == pytest.approx(1 / 3.6)
    assert parse_unit("m3/s").base_unit_exponents() == {"m": 3, "s": -1}
    with pytest.raises(UnitError, match="unknown unit 'furlong'"):
        parse_unit("furlong/s")
    with pytest.raises(UnitError, match="different dimensions"):
        parse_unit("m").conversion_to(parse_unit("Pa"))


def test_parameter_out_of_range_names_block_and_parameter():
    with pytest.raises(ParameterError, match=r"block 'lag1': parameter 'tau' = -1 s is below its minimum"):
        Lag("lag1", tau=-1.0)
    lag = Lag("lag2")
    with pytest.raises(ParameterError, match=r"block 'lag2': parameter 'tau' = nan is not finite"):
        lag.tau = float("nan")
    with pytest.raises(ParameterError, match=r"block 'lag3' \(Lag\) has no parameter 'tau_s'"):
        Lag("lag3", tau_s=1.0)


def test_parameters_from_a_set_by_key_and_overrides(tmp_path):
    class Spring(Block):
        stiffness = Parameter(key="return_spring_stiffness")
    base = load_parameter_set()
    assert Spring("s", base).stiffness == 1.8445e6
    assert Spring("s", with_overrides(base, {"return_spring_stiffness": 2e6})).stiffness == 2e6
    with pytest.raises(ParameterError, match="unknown parameter.*no_such_key"):
        with_overrides(base, {"no_such_key": 1.0})
    bad = tmp_path / "bad.toml"
    entry = ('value = 1.0\nunit = "m"\nmin = 0.0\nmax = 2.0\nsymbol = "x"\ndescription = "d"\n'
             'source = "s"\nrange_basis = "r"\n')
    bad.write_text(f"[a.x]\n{entry}[b.x]\n{entry}")
    with pytest.raises(ParameterError, match=r"bad.toml: key 'x' appears in two sections"):
        load_parameter_set(bad)


def test_unknown_port_names_both_ends():
    with pytest.raises(CompositionError, match=r"connection c.y -> lag.v: 'lag' has no input 'v'; its inputs: u"):
        System("s", [constant("c", 1.0, "m"), Lag("lag")], [("c.y", "lag.v")])
    with pytest.raises(CompositionError, match=r"connection c.z -> lag.u: 'c' has no output 'z'"):
        System("s", [constant("c", 1.0, "m"), Lag("lag")], [("c.z", "lag.u")])
    with pytest.raises(CompositionError, match=r"unknown block 'nope'"):
        System("s", [constant("c", 1.0, "m"), Lag("lag")], [("nope.y", "lag.u")])
    with pytest.raises(CompositionError, match=r"'y' is an output, not an input"):
        System("s", [Lag("a"), Lag("b")], [("a.y", "b.y")])


def test_input_driven_twice_names_both_drivers():
    with pytest.raises(CompositionError, match=r"input 'lag.u' is driven twice: by 'c1.y' and by 'c2.y'"):
        System("s", [constant("c1", 1.0, "m"), constant("c2", 2.0, "m"), Lag("lag")],
               [("c1.y", "lag.u"), ("c2.y", "lag.u")])


def test_unconnected_input_without_default():
    with pytest.raises(CompositionError, match=r"input 's.lag.u' is not connected and has no default \(unit m"):
        simulate(System("s", [Lag("lag")]), 1.0)


def test_incompatible_units_name_both_ends():
    with pytest.raises(CompositionError, match=r"incompatible units 'Pa' \(output c.y\) and 'm' \(input lag.u\)"):
        System("s", [constant("c", 1.0, "Pa"), Lag("lag")], [("c.y", "lag.u")])


def test_convertible_units_are_converted():
    s = System("s", [constant("c", 36.0, "km/h"), Integrator("i")], [("c.y", "i.u")])
    r = simulate(s, 1.0, output_step=0.5)
    assert r["s.i.u"][-1] == pytest.approx(10.0)
    assert r["s.i.y"][-1] == pytest.approx(1.0 + 10.0)


def test_algebraic_loop_is_reported_with_its_blocks():
    s = System("s", [Gain("g1"), Gain("g2"), Lag("lag")],
               [("g1.y", "g2.u"), ("g2.y", "g1.u"), ("g1.y", "lag.u")])
    with pytest.raises(CompositionError, match=r"algebraic loop .*s\.g[12]\.y -> s\.g[12]\.y.*blocks: s.g1, s.g2"):
        simulate(s, 1.0)


def test_feedthrough_loop_broken_by_a_state_is_not_a_loop():
    # lag (no feedthrough) -> gain -> lag: fine; analytic: dy/dt = (2y - y)/tau -> y = y0 e^{t/tau}
    class LagFrom1(Lag):
        x = State("m", start=1.0, abs_tol=1e-12)
    s = System("s", [LagFrom1("lag", tau=1.0), Gain("g")], [("lag.y", "g.u"), ("g.y", "lag.u")])
    r = simulate(s, 1.0, output_step=0.25)
    assert r["s.lag.y"] == pytest.approx(np.exp(r.time), rel=1e-7)


def test_port_level_schedule_when_block_order_is_cyclic():
    class Two(Block):
        """y1 from its state, y2 = 3 u (feedthrough)."""
        u = Input("m")
        y1 = Output("m")
        y2 = Output("m", depends_on=("u",))
        x = State("m", start=1.0)

        def outputs(self, t, x, u):
            return (x[0], 3.0 * u[0])

        def derivatives(self, t, x, u):
            return (0.0,)
    s = System("s", [Two("a"), Gain("g")], [("a.y1", "g.u"), ("g.y", "a.u")])
    r = simulate(s, 0.1, output_step=0.1)
    assert r["s.a.y2"][-1] == pytest.approx(3.0 * 2.0 * 1.0)


def test_first_order_lag_matches_analytic_solution():
    s = System("s", [constant("c", 2.0, "m"), Lag("lag")], [("c.y", "lag.u")])
    r = simulate(s, 2.0, output_step=0.01)
    assert r.time[-1] == pytest.approx(2.0) and len(r) == 201
    assert np.max(np.abs(r["s.lag.y"] - 2.0 * (1 - np.exp(-r.time / 0.5)))) < 1e-7


def test_sampled_block_zero_order_hold_matches_discrete_solution():
    # x' = u, u_k = -K x_k held over T: x_{k+1} = (1 - K T) x_k exactly
    T, K = 0.1, 2.0
    ctrl = DiscreteFeedback("ctrl", gain=K, sample_period=T)
    s = System("s", [Integrator("plant"), ctrl], [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")])
    r = simulate(s, 1.0, output_step=0.05)
    at_samples = r["s.plant.y"][::2]
    assert at_samples == pytest.approx((1 - K * T) ** np.arange(11), rel=1e-9)
    # between samples x is linear: the midpoint is the mean of its neighbours
    assert r["s.plant.y"][1] == pytest.approx(0.5 * (1 + (1 - K * T)), rel=1e-9)
    # the row at a sample instant shows the output held from that instant on
    assert r["s.ctrl.y"][2] == pytest.approx(-K * (1 - K * T))
    assert ctrl.memory["n_samples"] == 11


def test_state_event_is_located_by_the_solver():
    ball = Ball("ball")
    r = simulate(System("s", [ball]), 1.0, output_step=1e-3)
    t1 = math.sqrt(2 * 1.0 / 9.81)
    events = r.stats.events
    assert events[0][1:] == ("s.ball", "floor")
    assert events[0][0] == pytest.approx(t1, abs=1e-9)
    # the bounce leaves at e * impact speed: next impact 2 e v1 / g later
    assert events[1][0] == pytest.approx(t1 + 2 * 0.5 * 9.81 * t1 / 9.81, abs=1e-8)
    assert ball.memory["bounces"] == len(events)
    assert r["s.ball.height"].min() >= -1e-9


def test_step_source_breaks_the_integration():
    s = System("s", [step("u", 0.0, 1.0, 0.3, "m/s"), Integrator("i")], [("u.y", "i.u")])
    r = simulate(s, 1.0, output_step=0.1)
    assert r["s.i.y"][-1] == pytest.approx(1.0 + 0.7, rel=1e-10)


def test_table_source_interpolates():
    tb = table("tb", [0.0, 1.0, 2.0], [0.0, 2.0, 0.0], "m")
    assert tb.outputs(0.5, (), ())[0] == 1.0 and tb.outputs(3.0, (), ())[0] == 0.0


def test_subsystem_exposes_ports_and_aliases():
    inner = System("inner", [Lag("lag")], inputs={"u": "lag.u"}, outputs={"y": "lag.y"})
    outer = System("top", [constant("c", 1.0, "m"), inner], [("c.y", "inner.u")])
    r = simulate(outer, 1.0, output_step=0.5)
    assert r["top.inner.y"][-1] == pytest.approx(1 - math.exp(-2.0), rel=1e-7)
    assert np.array_equal(r["top.inner.y"], r["top.inner.lag.y"])


def test_finished_block_ends_the_run():
    class StopAt(SampledBlock):
        y = Output("1")

        def sample(self, t, u):
            self.memory["held_outputs"] = (t,)

        def finished(self, t):
            return t >= 0.25
    s = System("s", [StopAt("stop", sample_period=0.05), constant("c", 1.0, "m/s"), Integrator("i")],
               [("c.y", "i.u")])
    r = simulate(s, 1.0, output_step=0.01)
    assert r.stats.stopped_by == "finished"
    assert r.time[-1] == pytest.approx(0.25)
    assert r["s.i.y"][-1] == pytest.approx(1.25)


def test_result_writes_csv_with_units(tmp_path):
    s = System("s", [constant("c", 2.0, "m"), Lag("lag")], [("c.y", "lag.u")])
    r = simulate(s, 0.1, output_step=0.05)
    path = r.to_csv(tmp_path / "out" / "timeseries.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "time,s.c.y,s.lag.y,s.lag.u,s.lag.state.x"   # the header first, as CSV readers expect
    assert [r.units[c] for c in ("time", "s.c.y", "s.lag.y", "s.lag.u", "s.lag.state.x")] == ["s", "m", "m", "m", "m"]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert np.array_equal(data, r.data)


def test_input_jump_at_a_break_point_fires_the_event_it_crosses():
    class Threshold(Block):
        """Counts how often its input rises to 1 (an event the solver cannot see:
        the input jumps at a time event)."""
        u = Input("m")
        events = ("reached",)

        def event_indicators(self, t, x, u):
            return (1.0 - u[0] if not self.memory.get("hit") else 1.0,)

        def on_event(self, t, x, u, event):
            self.memory["hit"] = True
            self.memory["at"] = t
    th = Threshold("th")
    s = System("s", [step("u", 0.0, 2.0, 0.3, "m"), th, Lag("lag")], [("u.y", "th.u"), ("u.y", "lag.u")])
    r = simulate(s, 1.0, output_step=0.1)
    assert th.memory["at"] == pytest.approx(0.3)
    assert r.stats.events == [(pytest.approx(0.3), "s.th", "reached")]


def test_progress_reports_fraction_and_time_as_the_master_does():
    """One progress signature across the project: ``progress(fraction, t)`` (cosim.run's too)."""
    s = System("s", [constant("c", 2.0, "m"), Lag("lag")], [("c.y", "lag.u")])
    calls = []
    simulate(s, 0.3, output_step=0.05, progress=lambda fraction, t: calls.append((fraction, t)))
    assert calls and calls[-1] == (1.0, pytest.approx(0.3))
    assert all(f == pytest.approx(t / 0.3) for f, t in calls)
    assert [f for f, _ in calls] == sorted(f for f, _ in calls)
