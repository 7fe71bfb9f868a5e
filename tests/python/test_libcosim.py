"""A second importer: libcosim (Open Simulation Platform) couples the plant and controller FMUs.

libcosim's fixed-step master is a Jacobi scheme: every slave steps with the inputs transferred after the
previous step (the controller therefore sees the plant one communication step late), after an initial
propagation of the connected values. The same scheme written with fmpy gives the same trajectory, bit
for bit; both stay close to the sequential coupling of test_fmu.py (one step of measurement delay)."""
import os

import numpy as np
import pytest

from test_fmu import Slave, fmus  # noqa: F401  (fixture)

libcosim = pytest.importorskip("libcosimpy")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402,F401
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

STEP = 1e-3  # whole nanoseconds, as libcosim counts time
N = 500
STATES = ["u", "w", "theta", "q"]
CMDS = ["phi_0", "alpha_m", "alpha_0"]


def observe(ex, plant, n, names=STATES):
    """Steps `ex` `n` times; the plant's `names` (its body state) after each step."""
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    out = []
    for _ in range(n):
        assert ex.step()
        out.append(obs.last_real_values(plant, [vr[s] for s in names]))
    return np.array(out)


def run_libcosim(fmus, n=N, step=STEP, integers=(), reals=(("controller", "u_ref", 0.5),)):
    """The plant and controller coupled through libcosimpy's API; start values as (instance, name, value)."""
    ex = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=fmus["fmi2"][fmu], instance_name=name))
           for name, fmu in (("plant", "HawkmothPlant"), ("controller", "HawkmothController"))}
    p, c = idx["plant"], idx["controller"]

    def vr(i, name):
        return next(v.reference for v in ex.slave_variables(i) if v.name.decode() == name)

    for s in STATES:
        ex.connect_real_variables(p, vr(p, s), c, vr(c, s))
    for s in CMDS:
        ex.connect_real_variables(c, vr(c, "cmd_d_" + s), p, vr(p, "d_" + s))
    for inst, name, value in integers:
        ex.integer_initial_value(idx[inst], vr(idx[inst], name), value)
    for inst, name, value in reals:
        ex.real_initial_value(idx[inst], vr(idx[inst], name), value)
    return observe(ex, p, n)


def run_fmpy_jacobi(fmus, tmp_path):
    plant = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "jp")
    ctrl = Slave(fmus["fmi2"]["HawkmothController"], tmp_path, "jc")
    plant.init()
    ctrl.init(u_ref=0.5)

    def transfer():  # read every output first, then set every input
        x = plant.get(*STATES)
        cmd = ctrl.get(*["cmd_d_" + n for n in CMDS])
        ctrl.set(**dict(zip(STATES, x)))
        plant.set(**{"d_" + n: v for n, v in zip(CMDS, cmd)})

    transfer()
    transfer()  # initial propagation: the controller sees the plant's start before the first step
    out = []
    for k in range(N):
        plant.f.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        ctrl.f.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        transfer()
        out.append(plant.get(*STATES))
    return np.array(out)


def test_libcosim_reproduces_the_coupled_trajectory(fmus, tmp_path):
    a = run_libcosim(fmus)
    b = run_fmpy_jacobi(fmus, tmp_path)
    assert np.all(np.isfinite(a))
    assert np.max(np.abs(a - b)) < 1e-12, np.max(np.abs(a - b), axis=0)
    assert a[-1, 0] > 0.15  # following the 0.5 m/s command


def test_the_ssp_system_runs_in_libcosim_as_the_pair_coupled_by_hand(fmus, tmp_path):
    # HawkmothLoop.ssp: Model 2 flown by its beat-map servo through a w = 0.3 m/s step, 1 ms master step
    # (from the file's OSP annotation), against the same pair connected through libcosimpy's API.
    import zipfile

    ssp = os.path.join(os.path.dirname(fmus["fmi2"]["HawkmothPlant"]), "..", "HawkmothLoop.ssp")
    with zipfile.ZipFile(ssp) as z:
        z.extractall(tmp_path / "ssp")
    ex = CosimExecution.from_ssp_file(str(tmp_path / "ssp"))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    a = observe(ex, idx["plant"], 3000)
    b = run_libcosim(fmus, n=3000, step=1e-3, reals=(("controller", "w_ref", 0.3),),
                     integers=(("plant", "model", 2), ("controller", "model", 2), ("controller", "feedback", 3)))
    np.testing.assert_array_equal(a, b)
    print(f"HawkmothLoop.ssp in libcosim: mean w over the last second {a[-1000:, 1].mean():.4f} m/s (command 0.3)")
    assert abs(a[-1000:, 1].mean() - 0.3) < 0.03  # following the horizontal step


def test_fmpys_basic_ssp_importer_runs_the_system(fmus):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = os.path.join(os.path.dirname(fmus["fmi2"]["HawkmothPlant"]), "..", "HawkmothLoop.ssp")
    # fmpy's importer connects the FMUs but applies no parameter bindings: both run their defaults
    # (Model 1 and its beat-map servo, no command), so the pair hovers.
    r = simulate_ssp(ssp, stop_time=2.0, step_size=1e-3)
    assert len(r) >= 2000
    assert np.all(np.isfinite(r["plant.u"])) and abs(r["plant.w"][-500:].mean()) < 1e-3
