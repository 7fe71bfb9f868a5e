"""Run results as objects (python-control's `TimeResponseData` conveniences): named signals with units, the
dict they were, a beat mean that equals the one the CLI's summary takes, a table and a plot."""
import numpy as np
import pytest

import hawkmoth


def test_a_scenario_is_a_time_response_with_named_signals_and_units():
    r = hawkmoth.scenario(w_ref=0.3, model="m2", duration=2.0)
    assert isinstance(r, hawkmoth.TimeResponse) and isinstance(r, dict)
    assert r.d_w is r["d_w"] and r.summary is r["summary"]
    assert r.signals == ["d_u", "d_w", "d_theta", "d_q", "d_phi_0", "d_alpha_m", "d_alpha_0"]
    assert r.units["time"] == "s" and r.units["d_w"] == "m/s" and r.units["d_theta"] == "rad"
    assert r.command == {"u_ref": 0.0, "w_ref": 0.3, "theta_ref": 0.0}
    with pytest.raises(AttributeError, match="no signal or field 'speed'"):
        r.speed
    df = r.to_pandas()
    assert list(df.columns) == r.signals and df.index.name == "time" and len(df) == len(r.time)


def test_the_beat_mean_of_the_samples_is_the_summary_s_final_mean():
    # The last beat mean over a whole second of beats, from the written samples (every 10th grid point, 10 a
    # beat), against the summary's final mean from every grid point: the ripple cancels in both, to 2e-4 (measured 7.9e-5).
    r = hawkmoth.scenario(w_ref=0.3, model="m2", duration=3.0)
    t, m = r.beat_mean("d_w")
    last_second = t > t[-1] - 1.0 + 1e-9
    per_beat = int(round(r.period / (r.time[1] - r.time[0])))
    assert per_beat == 10
    mean = np.mean(m[last_second][::per_beat])
    assert abs(mean - r.summary["final_mean_deviation"]["d_w"]) < 2e-4
    # The instantaneous samples ripple far more than that at the beat.
    assert np.ptp(r.d_w[-per_beat:]) > 0.3


def test_the_amplitude_servo_s_fourth_control_is_a_signal():
    r = hawkmoth.scenario(u_ref=0.3, model="m2", feedback="beat-map-amplitude", duration=1.0)
    assert "d_phi_m" in r.signals and r.units["d_phi_m"] == "rad"


def test_plot_draws_each_signal_with_its_unit_and_overlays_runs(tmp_path):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    per = hawkmoth.scenario(u_ref=0.1, duration=2.0)
    fig = per.plot(["d_u", "d_alpha_m"])
    axes = fig.axes
    assert [a.get_ylabel() for a in axes] == ["d_u (m/s)", "d_alpha_m (rad)"]
    labels = [l.get_label() for l in axes[0].get_lines()]
    assert labels == ["periodic, in the beat", "periodic, beat mean", "command"]
    lin = hawkmoth.scenario(u_ref=0.1, duration=2.0, fidelity="linear")
    lin.plot(["d_u", "d_alpha_m"], ax=axes)
    assert [l.get_label() for l in axes[0].get_lines()][-1] == "linear"
    fig.savefig(tmp_path / "runs.png", dpi=80)
    assert (tmp_path / "runs.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="no signal 'd_phi_m'"):
        per.plot(["d_phi_m"])
    sim = hawkmoth.simulate(model="m1", duration=0.5)
    assert sim.signals == ["u", "w", "theta", "q"] and sim.plot().axes[0].get_ylabel() == "u (m/s)"
    batch = hawkmoth.simulate_batch([{}], [[0.0, 0.47, 0.0]], [[0.0, 0.0, 1.5707963267948966, 0.0]], duration=0.2)
    assert isinstance(batch[0], hawkmoth.TimeResponse) and batch[0].beat_mean("u")[0].size > 0
