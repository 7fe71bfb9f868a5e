"""The wind in co-simulation: the plants' wind inputs, the HawkmothWind FMU, and HawkmothGustLoop.ssp.

The wind is sampled at each RK4 grid point and held over the step, in core as in an FMU whose wind input is
held over its communication step; so the closed-loop FMU fed by the wind FMU at the grid step flies the
run the command line flies with the same gust and turbulence, and libcosim's run of the SSP is the same
Jacobi coupling written by hand with fmpy, to rounding."""
import os
import subprocess
import zipfile

import numpy as np
import pytest

from conftest import HAWKMOTH
from test_fmu import H, Slave, fmus  # noqa: F401  (fixture)

BODY = ("u", "w", "theta", "q")
GUST = dict(gust_horizontal_amplitude=0.2, gust_horizontal_start=0.1, gust_horizontal_duration=0.2)
TURBULENCE = dict(turbulence_intensity=0.05, turbulence_scale=1.0, turbulence_speed=0.3, turbulence_record=1.0)


def wind_slave(fmus, tmp_path, name, seed=None, **params):
    w = Slave(fmus["fmi2"]["HawkmothWind"], tmp_path, name)
    w.f.setupExperiment(startTime=0.0)
    w.f.enterInitializationMode()
    w.set(**params)
    if seed is not None:
        w.f.setInteger([w.vr["turbulence_seed"]], [seed])
    w.f.exitInitializationMode()
    return w


def closed_loop_in(fmus, tmp_path, name, steps, wind=None):
    """Model 2 holding its exact hover under the beat-map servo, its wind inputs fed from `wind` at every
    grid step (still air without)."""
    c = Slave(fmus["fmi2"]["HawkmothClosedLoop"], tmp_path, name)
    c.f.setupExperiment(startTime=0.0)
    c.f.enterInitializationMode()
    c.f.setInteger([c.vr["model"]], [2])
    c.f.exitInitializationMode()
    out = []
    for k in range(steps):
        if wind is not None:
            h, v = wind.get("wind_horizontal", "wind_vertical")
            c.set(wind_horizontal=h, wind_vertical=v)
            wind.f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        c.f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        out.append(c.get(*BODY))
    return np.array(out)


def cli_run(steps, *wind):
    r = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--feedback", "beat-map",
                        "--duration", str(steps * H), "--decimate", "1", "--csv", "-", *wind],
                       capture_output=True, text=True)
    assert r.returncode in (0, 4), r.stderr
    return np.array([[float(c) for c in line.split(",")] for line in r.stdout.splitlines()[1:]])[1:, 1:5]


def test_the_wind_fmu_outputs_the_gust_and_the_seeded_turbulence(fmus, tmp_path):
    w = wind_slave(fmus, tmp_path, "gust", steady_vertical=0.05, **GUST)
    got = []
    for k in range(1200):
        got.append(w.get("wind_horizontal", "wind_vertical"))
        w.f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    got = np.array(got)
    t = np.arange(1200) * H
    s = (t - 0.1) / 0.2
    gust = np.where((s >= 0) & (s <= 1), 0.1 * (1 - np.cos(2 * np.pi * s)), 0.0)
    np.testing.assert_allclose(got[:, 0], gust, atol=1e-15)
    np.testing.assert_array_equal(got[:, 1], 0.05)

    def turbulence(seed, name):
        # Each instance from its own extracted copy (overwriting a loaded library would crash the process).
        w = wind_slave(fmus, tmp_path, name, seed=seed, **TURBULENCE)
        rows = []
        for k in range(300):
            w.f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            rows.append(w.get("wind_horizontal", "wind_vertical"))
        # The record is a second long: a step past it is refused, and the instance says why.
        with pytest.raises(Exception):
            w.f.doStep(currentCommunicationPoint=300 * H, communicationStepSize=1.0)
        return np.array(rows)

    a, b, c = turbulence(7, "a"), turbulence(7, "b"), turbulence(8, "c")
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3 and np.all(np.abs(a) < 0.5)


def test_the_closed_loop_fmu_fed_by_the_wind_fmu_flies_the_command_lines_run(fmus, tmp_path):
    steps = 1500  # half a second: the gust, and the recovery under way
    calm_fmu = closed_loop_in(fmus, tmp_path, "calm", steps)
    calm_cli = cli_run(steps)
    wind = wind_slave(fmus, tmp_path, "w", seed=3, **GUST, **TURBULENCE)
    windy_fmu = closed_loop_in(fmus, tmp_path, "windy", steps, wind)
    windy_cli = cli_run(steps, "--gust", "horizontal=0.2,start=0.1,duration=0.2",
                        "--turbulence", "intensity=0.05,scale=1,speed=0.3,seed=3")
    # The same run: the wind's effect (windy minus calm) through the FMUs and through the command line.
    moved = np.max(np.abs(windy_cli - calm_cli), axis=0)
    diff = np.max(np.abs((windy_fmu - calm_fmu) - (windy_cli - calm_cli)), axis=0)
    print(f"closed-loop FMU fed by the wind FMU against `hawkmoth scenario --gust --turbulence`: the wind moves "
          f"u, w, theta, q by up to {moved}; the two differ by {diff}")
    assert moved[1] > 0.01 and np.all(diff < 1e-9), diff


OBSERVED = BODY + ("w_beat_mean",)


def test_the_gust_loop_ssp_runs_in_libcosim_as_the_three_fmus_coupled_by_hand(fmus, tmp_path):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution

    from test_libcosim import observe

    ssp = os.path.join(os.path.dirname(fmus["fmi2"]["HawkmothPlant"]), "..", "HawkmothGustLoop.ssp")
    with zipfile.ZipFile(ssp) as z:
        z.extractall(tmp_path / "ssp")
    ex = CosimExecution.from_ssp_file(str(tmp_path / "ssp"))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    n, step = 3000, 1e-3
    a = observe(ex, idx["plant"], n, OBSERVED)

    # libcosim's fixed-step master by hand: every slave steps on the values transferred after the last step.
    plant = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "jp")
    ctrl = Slave(fmus["fmi2"]["HawkmothController"], tmp_path, "jc")
    for s in (plant, ctrl):
        s.f.setupExperiment(startTime=0.0)
        s.f.enterInitializationMode()
        s.f.setInteger([s.vr["model"], s.vr["trim"]], [2, 2])
    ctrl.f.setInteger([ctrl.vr["feedback"]], [3])
    for s in (plant, ctrl):
        s.f.exitInitializationMode()
    wind = wind_slave(fmus, tmp_path, "jw", gust_horizontal_amplitude=0.2, gust_horizontal_start=1.0,
                      gust_horizontal_duration=0.5)
    cmds = ["phi_0", "alpha_m", "alpha_0"]

    def transfer():
        x = plant.get(*BODY)
        cmd = ctrl.get(*["cmd_d_" + c for c in cmds])
        air = wind.get("wind_horizontal", "wind_vertical")
        ctrl.set(**dict(zip(BODY, x)))
        plant.set(**{"d_" + c: v for c, v in zip(cmds, cmd)}, wind_horizontal=air[0], wind_vertical=air[1])

    transfer()
    transfer()
    b = []
    for k in range(n):
        for s in (wind, plant, ctrl):
            s.f.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
        transfer()
        b.append(plant.get(*OBSERVED))
    b = np.array(b)
    # Equal to rounding: libcosim counts time in nanoseconds, so its communication points are not k * 1e-3
    # to the last bit, and the gust read at them differs in its last bits (nothing differs before it starts).
    np.testing.assert_array_equal(a[:999], b[:999])
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # The beat mean of w (the ripple drops out): pushed by the gust, then brought back.
    t = (np.arange(n) + 1) * step
    during = np.max(np.abs(a[(t > 1.0) & (t < 2.0), 4]))
    after = np.max(np.abs(a[t > 2.8, 4]))
    print(f"HawkmothGustLoop.ssp in libcosim: peak |beat mean of w| {during:.4f} m/s in the gust, {after:.4f} m/s "
          "from 2.8 s")
    assert during > 0.05 and after < 0.3 * during
