"""Recording analysis (velkin_core.recording): derivatives, metrics against an independent SVD, events
against ground truth, torques against statics, dropped samples, and chunked = one pass."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velkin_core import VelkinError, jacobian, load_robot
from velkin_core.recording import RecordingAnalyzer
from velkin_core.recording_streams import Envelope, Runs
from velkin_core.statics import joint_torques

UR5E = load_robot("ur5e")
Q0 = np.array([0.3, -1.2, 1.1, -0.6, 0.8, 0.4])


def analyse(t, q, chunks=1, **kw):
    """Feed the arrays in ``chunks`` pieces (or at the given split indices) and return finish().to_dict()."""
    extra = {k: kw.pop(k) for k in ("qdot", "effort", "wrench") if k in kw}
    a = RecordingAnalyzer(UR5E, **kw)
    pieces = np.array_split(np.arange(len(t)), chunks) if np.isscalar(chunks) else np.split(np.arange(len(t)), chunks)
    for idx in pieces:
        a.add(t[idx], q[idx], **{k: v[idx] for k, v in extra.items()})
    return a.finish()


def wrist_crossing(N=2000, T=4.0):
    """UR5e sweeping q5 (wrist_2) linearly from -0.4 to 0.4 rad over T s: a wrist singularity at q5 = 0 (between samples for even N)."""
    t = np.linspace(0.0, T, N)
    q = np.tile(Q0, (N, 1))
    q[:, 4] = np.linspace(-0.4, 0.4, N)
    q[:, 0] += 0.2 * np.sin(t)
    return t, q


def eventful_recording():
    """A wrist crossing with a velocity glitch, a timestamp gap, a joint near its upper limit, a noisy stretch
    (acceleration spikes near the threshold), measured velocities on every other sample of the first half, efforts and a
    tool-frame wrench on some samples."""
    rng = np.random.default_rng(3)
    t, q = wrist_crossing(3001, 6.0)
    t[2000:] += 0.05
    q[2500:2900, 2] += rng.normal(0, 1e-3, 400)
    q[:, 5] = UR5E.upper[5] - 0.3 + 0.29 * np.sin(np.pi * t / 6.0)
    qdot = np.full_like(q, np.nan)
    qdot[:1500:2] = rng.normal(0, 0.1, q[:1500:2].shape)
    qdot[1200, 2] = 2.5
    effort = rng.normal(0, 5, q.shape)
    effort[:100] = np.nan
    wrench = np.tile([10.0, -5.0, 20.0, 0.5, 0.2, -0.1], (len(t), 1))
    wrench[:500] = np.nan
    return t, q, {"qdot": qdot, "effort": effort, "wrench": wrench, "wrench_frame": "tool"}


def assert_same(a, b, path="summary"):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12, nan_ok=True), path
    else:
        assert a == b, path


def test_near_singular_interval_and_minimum_match_an_independent_svd():
    t, q = wrist_crossing()
    q[:, 4] += 1e-4  # off the midpoint: the two samples nearest q5 = 0 would tie exactly, and argmin pick either
    d = analyse(t, q, chunks=5, sigma_threshold=0.05).to_dict()
    s = np.array([np.linalg.svd(jacobian(UR5E, qi), compute_uv=False) for qi in q])
    below = np.flatnonzero(s[:, -1] < 0.05)
    assert below.size and np.all(np.diff(below) == 1)  # one contiguous interval around q5 = 0
    assert d["near_singular_intervals"] == [[t[below[0]], t[below[-1]]]]
    w = np.prod(s, axis=1)
    assert d["t_manipulability_min"] == t[np.argmin(w)]
    assert d["manipulability_min"] == pytest.approx(w.min(), rel=1e-6, abs=1e-12)
    assert d["condition_number_max"] == pytest.approx((s[:, 0] / s[:, -1]).max(), rel=1e-6)
    assert abs(q[np.argmin(w), 4]) < 1e-3
    assert d["near_singular_events"][0]["class"] == "wrist"
    assert d["singular_class_samples"]["wrist"] == below.size


def test_differentiated_velocities_and_accelerations_on_a_non_uniform_grid():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.0009, 0.0011, 4000))
    t -= t[0]
    q = np.tile(Q0, (t.size, 1))
    q[:, 1] += 0.5 * np.sin(2.0 * t)
    d = analyse(t, q, chunks=3).to_dict()
    assert d["velocity_source"] == {"messages": 0, "differentiated": t.size}
    assert d["joint_velocity_max"]["shoulder_lift_joint"] == pytest.approx(1.0, abs=1e-4)
    assert d["joint_acceleration_max"]["shoulder_lift_joint"] == pytest.approx(2.0, abs=2e-2)
    assert d["joint_velocity_max"]["elbow_joint"] < 1e-9


def test_measured_velocities_are_used_where_present():
    t, q = wrist_crossing(500)
    qdot = np.full_like(q, 0.25)
    qdot[:, 3] = -1.5
    d = analyse(t, q, qdot=qdot).to_dict()
    assert d["velocity_source"] == {"messages": 500, "differentiated": 0}
    assert d["joint_velocity_max"]["wrist_1_joint"] == 1.5
    assert d["joint_velocity_max"]["shoulder_pan_joint"] == 0.25


def test_tool_speed_and_path_length_of_a_pure_base_rotation():
    """Joint 1 turning at 0.5 rad/s through 1 rad: the tool moves on a circle of radius rho = its distance from z0."""
    t = np.linspace(0.0, 2.0, 2001)
    q = np.tile(Q0, (t.size, 1))
    q[:, 0] = 0.5 * t
    d = analyse(t, q, chunks=4).to_dict()
    p = jacobian(UR5E, Q0, with_pose=True)[1][:3, 3]
    rho = np.hypot(p[0], p[1])
    assert d["tool_path_length"] == pytest.approx(rho * 1.0, rel=1e-6)
    assert d["tool_speed_max"] == pytest.approx(0.5 * rho, rel=1e-9)
    assert d["tool_angular_speed_max"] == pytest.approx(0.5, rel=1e-9)
    assert d["duration"] == 2.0


def test_limit_approach_velocity_spike_and_gap_events():
    t, q, kw = eventful_recording()
    s = analyse(t, q, **kw)
    d = s.to_dict()
    margin = 0.05 * (UR5E.upper[5] - UR5E.lower[5])
    inside = np.flatnonzero(UR5E.upper[5] - q[:, 5] < margin)
    upper = [e for e in d["limit_approaches"] if e["kind"] == "position_upper"]
    assert [(e["joint"], e["t_start"], e["t_end"]) for e in upper] == [("wrist_3_joint", t[inside[0]], t[inside[-1]])]
    assert upper[0]["extreme"] == pytest.approx((UR5E.upper[5] - q[:, 5]).min())
    spikes = [(e["joint"], e["t_extreme"]) for e in d["velocity_spikes"]]
    assert ("elbow_joint", t[1200]) in spikes
    assert d["timestamp_gaps"] == [[t[1999], t[2000]]]
    assert d["median_sample_interval"] == pytest.approx(0.002, rel=0.02)


def test_smooth_motion_has_no_spikes_or_gaps():
    t, q = wrist_crossing()
    d = analyse(t, q).to_dict()
    assert d["velocity_spikes"] == [] and d["acceleration_spikes"] == [] and d["timestamp_gaps"] == []
    assert d["limit_approaches"] == []


def test_wrench_torques_match_statics_and_effort_peaks():
    t, q, kw = eventful_recording()
    d = analyse(t, q, chunks=7, **kw).to_dict()
    F = kw["wrench"][600]
    tau = np.array([joint_torques(UR5E, qi, F, frame="tool") for qi in q[500:]])
    expected = np.abs(tau).max(axis=0)
    assert list(d["wrench_torque_max"].values()) == pytest.approx(expected, rel=1e-9)
    assert d["wrench_samples"] == len(t) - 500
    assert list(d["joint_effort_max"].values()) == pytest.approx(np.abs(kw["effort"][100:]).max(axis=0))
    assert d["effort_samples"] == len(t) - 100


def test_no_effort_or_wrench_gives_empty_peaks():
    t, q = wrist_crossing(100)
    d = analyse(t, q).to_dict()
    assert d["joint_effort_max"] == {} and d["wrench_torque_max"] == {} and d["wrench_samples"] == 0


def test_repeated_stamps_and_non_finite_positions_are_dropped_and_counted():
    t, q = wrist_crossing(1000)
    t2, q2 = t.copy(), q.copy()
    t2[500] = t2[499]  # a repeated stamp
    t2[700] = t2[600]  # a stamp that goes back
    q2[800, 2] = np.nan
    d = analyse(t2, q2, chunks=3).to_dict()
    assert d["samples"] == 997
    assert d["dropped_samples"] == {"non_increasing_stamp": 2, "non_finite_position": 1}
    keep = np.setdiff1d(np.arange(1000), [500, 700, 800])
    assert d["manipulability_min"] == analyse(t[keep], q[keep]).to_dict()["manipulability_min"]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 3000), min_size=1, max_size=12, unique=True))
def test_chunked_accumulation_equals_one_pass(splits):
    """The accumulator fed in any chunking (chunks of 1..N samples, also empty ones) gives the one-pass result."""
    t, q, kw = eventful_recording()
    one = analyse(t, q, **kw)
    many = analyse(t, q, chunks=sorted(splits), **kw)
    assert_same(one.to_dict(), many.to_dict())
    for name in ("t_first", "t_last", "first", "low", "high"):
        np.testing.assert_allclose(getattr(many.series, name), getattr(one.series, name), rtol=1e-9, atol=1e-12)


def test_tiny_chunks_equal_one_pass():
    """Chunks of 1 to 7 samples put a chunk boundary next to every sample, spikes and event edges included."""
    t, q, kw = eventful_recording()
    splits = np.cumsum(np.resize(np.arange(1, 8), 800))
    one = analyse(t, q, **kw)
    many = analyse(t, q, chunks=splits[splits < len(t)], **kw)
    assert_same(one.to_dict(), many.to_dict())


def test_metrics_of_each_sample_do_not_depend_on_the_chunking_bit_for_bit():
    """The batched metrics rotate each block of 64 configurations until its last matrix converges, so a σ near zero
    depends on its block-mates in its last digits: the analyzer finalises whole blocks counted from the first
    sample, and every sample gets the same metrics, bit for bit, whatever the chunks it came in."""
    t, q = wrist_crossing(4001, 8.0)
    q[:, 4] = np.linspace(-2e-3, 2e-3, len(t))  # σmin down to ~1e-7 of the arm's scale

    def sigmas(chunks):
        seen = []
        a = RecordingAnalyzer(UR5E, on_metrics=lambda m: seen.append(m.sigma_min.copy()))
        for idx in np.split(np.arange(len(t)), chunks):
            a.add(t[idx], q[idx])
        summary = a.finish()
        return np.concatenate(seen), summary

    one, one_summary = sigmas([])
    assert one.min() < 1e-5
    for chunks in ([1000, 2000, 3000], [37, 1001, 2222, 3999], list(range(7, 4001, 300))):
        many, many_summary = sigmas(chunks)
        assert many.tobytes() == one.tobytes(), chunks
        assert many_summary.to_dict()["sigma_min_min"] == one_summary.to_dict()["sigma_min_min"]
        for name in ("first", "low", "high"):
            assert getattr(many_summary.series, name).tobytes() == getattr(one_summary.series, name).tobytes()


def test_column_major_input_is_analysed_alike_in_the_c_ordered_kernels():
    """Arrays in any memory order (a Fortran-ordered q, say) give the same summary, and the kernels only ever see
    C-ordered rows (the layout the warm-up compiles: another one would compile at run time): the analyzer copies."""
    from velkin_core import recording

    t, q = wrist_crossing(500, 1.0)
    effort = np.ones_like(q)
    summaries = []
    for order in ("C", "F"):
        a = RecordingAnalyzer(UR5E)
        a.add(t, np.asarray(q, order=order), effort=np.asarray(effort, order=order))  # analyse() would copy them
        summaries.append(a.finish().to_dict())
    assert_same(summaries[1], summaries[0])
    layouts = {arg.layout for sig in recording.joint_watch_into.signatures for arg in sig if hasattr(arg, "layout")}
    assert layouts == {"C"}, layouts


def test_envelope_keeps_extremes_within_its_capacity():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(10_007, 2))
    e = Envelope(("a", "b"), capacity=50)
    for idx in np.array_split(np.arange(len(x)), 13):
        e.add(np.arange(len(x), dtype=float)[idx], x[idx])
    s = e.series()
    assert len(s.t_first) <= 100
    first, low, high = s.column("b")
    assert low.min() == x[:, 1].min() and high.max() == x[:, 1].max()
    size = e.size
    np.testing.assert_array_equal(s.t_first, np.arange(0, len(x), size))
    np.testing.assert_array_equal(first, x[::size, 1])


def test_runs_split_across_chunks_and_capped_storage():
    t = np.arange(20, dtype=float)
    mask = np.zeros(20, bool)
    mask[[2, 3, 4, 9, 10, 15]] = True
    value = -t
    runs = Runs("min", keep=2)
    for idx in ([0, 1, 2, 3], [4, 5, 6, 7, 8, 9], [10], [11, 12, 13, 14, 15], [16, 17, 18, 19]):
        runs.add(t[idx], mask[idx], value[idx])
    stored = runs.finish()
    assert runs.count == 3
    assert [(r.t_start, r.t_end, r.extreme, r.t_extreme) for r in stored] == [(2, 4, -4, 4), (9, 10, -10, 10)]


def test_a_single_sample_is_analysed():
    d = analyse(np.array([0.0]), Q0[None]).to_dict()
    assert d["samples"] == 1 and d["duration"] == 0.0
    assert d["joint_velocity_max"]["elbow_joint"] == 0.0


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"sigma_threshold": -1.0}, "sigma_threshold"),
        ({"gap_factor": 0.0}, "gap_factor"),
        ({"limit_margin": 1.0}, "limit_margin"),
        ({"spike_fraction": float("nan")}, "spike_fraction"),
        ({"wrench_frame": "world"}, "wrench_frame"),
    ],
)
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(VelkinError, match=field):
        RecordingAnalyzer(UR5E, **kw)


def test_bad_shapes_and_empty_recordings_raise():
    a = RecordingAnalyzer(UR5E)
    with pytest.raises(VelkinError, match=r"q: expected shape \(3, 6\).*shoulder_pan_joint"):
        a.add(np.arange(3.0), np.zeros((3, 5)))
    with pytest.raises(VelkinError, match="qdot"):
        a.add(np.arange(3.0), np.zeros((3, 6)), qdot=np.zeros((3, 7)))
    with pytest.raises(VelkinError, match="no sample"):
        RecordingAnalyzer(UR5E).finish()


@pytest.mark.parametrize("grid", ["uniform", "jittered"])
def test_compiled_derivatives_equal_numpy_gradient_bit_for_bit(grid):
    """recording's compiled q̇, q̈ are numpy.gradient's (edge_order 1) to the last bit, on uniform and uneven grids."""
    from velkin_core.recording import _gradient

    rng = np.random.default_rng(5)
    t = np.arange(200) * 0.25 if grid == "uniform" else np.cumsum(rng.uniform(0.001, 0.003, 200))
    x = rng.normal(size=(200, 6))
    np.testing.assert_array_equal(_gradient(t, x), np.gradient(x, t, axis=0))
    np.testing.assert_array_equal(_gradient(t[:2], x[:2]), np.gradient(x[:2], t[:2], axis=0))
    np.testing.assert_array_equal(_gradient(t[:1], x[:1]), np.zeros((1, 6)))
