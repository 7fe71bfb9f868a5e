"""A second importer: libcosim (Open Simulation Platform) couples the plant and controller FMUs.

libcosim's fixed-step master is a Jacobi scheme: every slave steps with the inputs transferred after the
previous step (the controller therefore sees the plant one communication step late), after an initial
propagation of the connected values. The same scheme written with fmpy gives the same trajectory, bit
for bit; both stay close to the sequential coupling of test_fmu.py (one step of measurement delay)."""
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


def run_libcosim(fmus):
    ex = CosimExecution.from_step_size(step_size=int(round(STEP * 1e9)))
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=fmus["fmi2"]["HawkmothPlant"], instance_name="plant"))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=fmus["fmi2"]["HawkmothController"], instance_name="ctrl"))

    def vr(idx, name):
        return next(v.reference for v in ex.slave_variables(idx) if v.name.decode() == name)

    for n in STATES:
        ex.connect_real_variables(p, vr(p, n), c, vr(c, n))
    for n in CMDS:
        ex.connect_real_variables(c, vr(c, "cmd_d_" + n), p, vr(p, "d_" + n))
    ex.real_initial_value(c, vr(c, "u_ref"), 0.5)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    out = []
    for _ in range(N):
        assert ex.step()
        out.append(obs.last_real_values(p, [vr(p, n) for n in STATES]))
    return np.array(out)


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
