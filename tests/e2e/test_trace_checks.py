"""The trace oracles every job test relies on must themselves catch what they claim to catch."""
import numpy as np

from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import concat_traces, synthetic_trace

PROG = "G21G90\nM4S1000\nG0X0Y0\nG1X10F600\nG1X10Y10\nG0X0Y0\nM5\n"


def cut_then_rapid(rapid_power=0.0, gap=0.0):
    a = synthetic_trace([(0, 0), (10, 0), (10, 10)], 600, 1.0)
    b = synthetic_trace([(10, 10), (0, 0)], 3000, rapid_power, t0=a["t_s"][-1] + gap)
    return concat_traces(a, b)


def test_clean_trace_is_safe_and_fully_cut_once():
    tr = cut_then_rapid()
    assert violations(tr, PROG) == []
    cov = cut_coverage(tr, PROG)
    assert [c[0] for c in cov] == [3, 4]
    for _, length, cut, twice in cov:
        assert cut > length - 0.05 and twice < 1e-9


def test_power_on_a_rapid_is_caught_even_over_a_cut():
    v = violations(cut_then_rapid(rapid_power=0.3), PROG)
    assert v and all(rule == "rapid" for _, rule, _ in v)


def test_power_with_door_open_is_caught_after_one_tick():
    tr = cut_then_rapid()
    n = len(tr["state"])
    tr["state"] = ["Run"] * (n // 4) + ["Door:0"] * (n - n // 4)
    v = violations(tr, PROG)
    assert any(rule == "door" for _, rule, _ in v)


def test_standing_still_in_m4_with_power_is_caught():
    a = synthetic_trace([(0, 0), (5, 0)], 600, 1.0)
    t1 = a["t_s"][-1]
    still = {"t_s": np.array([t1 + 0.001, t1 + 0.5]), "x_mm": np.array([5.0, 5.0]), "y_mm": np.zeros(2),
             "z_mm": np.zeros(2), "power": np.array([1.0, 1.0]), "state": ["Hold:0", "Hold:0"]}
    b = synthetic_trace([(5, 0), (10, 0), (10, 10)], 600, 1.0, t0=t1 + 0.501)
    v = violations(concat_traces(a, still, b), PROG)
    assert any(rule == "stopped" for _, rule, _ in v)


def test_power_in_a_hold_is_allowed_only_while_an_m4_cut_slows_down():
    # an M4 cut decelerating to a feed hold keeps its speed-scaled power (the firmware cuts to the stop); M3 has no
    # scaling, so power in Hold there is caught after one tick
    for prog, caught in ((PROG, False), (PROG.replace("M4", "M3"), True)):
        tr = cut_then_rapid()
        n = len(tr["state"])
        tr["state"] = ["Run"] * (n // 8) + ["Hold"] * (n // 8) + ["Run"] * (n - 2 * (n // 8))
        v = violations(tr, prog)
        assert any(rule == "stopped" for _, rule, _ in v) == caught, (prog, v)


def test_recut_and_missing_parts_are_measured():
    a1 = synthetic_trace([(0, 0), (6, 0)], 600, 1.0)
    a2 = synthetic_trace([(4, 0), (10, 0), (10, 10)], 600, 1.0, t0=a1["t_s"][-1] + 1)
    cov = dict((k, (c, t)) for k, _, c, t in cut_coverage(concat_traces(a1, a2), PROG))
    assert abs(cov[3][1] - 2.0) < 0.05          # 4..6 mm cut twice
    b1 = synthetic_trace([(0, 0), (6, 0)], 600, 1.0)
    b2 = synthetic_trace([(8, 0), (10, 0), (10, 10)], 600, 1.0, t0=b1["t_s"][-1] + 1)
    cov = dict((k, (c, t)) for k, _, c, t in cut_coverage(concat_traces(b1, b2), PROG))
    assert abs(cov[3][0] - 8.0) < 0.05          # 6..8 mm never cut
