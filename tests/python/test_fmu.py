"""The FMUs, through fmpy: validation, exports, simulation, coupling, state, and bad input."""
import ctypes
import os
import time
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from conftest import HAWKMOTH

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
MODELS = ["HawkmothPlant", "HawkmothController", "HawkmothClosedLoop", "HawkmothDrivenPlant", "HawkmothWind"]
H = 1.0 / 3000.0  # the internal step at 30 Hz, 100 steps per beat

FMI2_FUNCTIONS = """GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment EnterInitializationMode
ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean GetString SetReal SetInteger SetBoolean SetString
GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate
GetDirectionalDerivative EnterEventMode NewDiscreteStates EnterContinuousTimeMode CompletedIntegratorStep SetTime
SetContinuousStates GetDerivatives GetEventIndicators GetContinuousStates GetNominalsOfContinuousStates
SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus GetRealStatus
GetIntegerStatus GetBooleanStatus GetStringStatus""".split()

FMI3_FUNCTIONS = """GetVersion SetDebugLogging InstantiateModelExchange InstantiateCoSimulation InstantiateScheduledExecution
FreeInstance EnterInitializationMode ExitInitializationMode EnterEventMode Terminate Reset GetFloat32 GetFloat64 GetInt8
GetUInt8 GetInt16 GetUInt16 GetInt32 GetUInt32 GetInt64 GetUInt64 GetBoolean GetString GetBinary GetClock SetFloat32
SetFloat64 SetInt8 SetUInt8 SetInt16 SetUInt16 SetInt32 SetUInt32 SetInt64 SetUInt64 SetBoolean SetString SetBinary
SetClock GetNumberOfVariableDependencies GetVariableDependencies GetFMUState SetFMUState FreeFMUState
SerializedFMUStateSize SerializeFMUState DeserializeFMUState GetDirectionalDerivative GetAdjointDerivative
EnterConfigurationMode ExitConfigurationMode GetIntervalDecimal GetIntervalFraction GetShiftDecimal GetShiftFraction
SetIntervalDecimal SetIntervalFraction SetShiftDecimal SetShiftFraction EvaluateDiscreteStates UpdateDiscreteStates
EnterContinuousTimeMode CompletedIntegratorStep SetTime SetContinuousStates GetContinuousStateDerivatives
GetEventIndicators GetContinuousStates GetNominalsOfContinuousStates GetNumberOfEventIndicators
GetNumberOfContinuousStates EnterStepMode GetOutputDerivatives DoStep ActivateModelPartition""".split()


@pytest.fixture(scope="module")
def fmus():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, capture_output=True, timeout=900)
    return {v: {m: os.path.join(ROOT, "target", "fmu", v, f"{m}.fmu") for m in MODELS} for v in ("fmi2", "fmi3")}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("model", MODELS)
def test_validate_finds_nothing(fmus, version, model):
    assert validate_fmu(fmus[version][model]) == []


def test_every_fmi_function_is_exported(fmus, tmp_path):
    for version, names, platform in [("fmi2", FMI2_FUNCTIONS, "linux64"), ("fmi3", FMI3_FUNCTIONS, "x86_64-linux")]:
        d = extract(fmus[version]["HawkmothPlant"], str(tmp_path / version))
        so = os.path.join(d, "binaries", platform, "HawkmothPlant.so")
        syms = set(l.split()[-1] for l in subprocess.run(["nm", "-D", "--defined-only", so], capture_output=True, text=True, check=True).stdout.splitlines())
        missing = [version + n for n in names if version + n not in syms]
        assert not missing, missing


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("model", MODELS)
def test_simulate_with_defaults(fmus, version, model):
    r = simulate_fmu(fmus[version][model], stop_time=0.5, output_interval=0.001)
    assert len(r) == 501
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name])), name


def test_simulate_with_an_input_step(fmus):
    sig = np.array([(0.0, 0.0), (0.2, 0.0), (0.2, 0.3), (3.0, 0.3)], dtype=[("time", float), ("u_ref", float)])
    r = simulate_fmu(fmus["fmi2"]["HawkmothClosedLoop"], stop_time=3.0, output_interval=0.001, input=sig)
    assert abs(np.mean(r["u"][-300:]) - 0.3) < 0.03
    sig = np.array([(0.0, 0.0), (0.1, 0.0), (0.1, 0.02), (0.3, 0.02)], dtype=[("time", float), ("d_alpha_m", float)])
    r = simulate_fmu(fmus["fmi3"]["HawkmothPlant"], stop_time=0.3, output_interval=0.001, input=sig)
    assert r["alpha_m"][-1] == pytest.approx(r["alpha_m_trim"][-1] + 0.02)
    assert r["u"][-1] > r["u"][100]  # more lift: it climbs


class Slave:
    """An FMI 2.0 co-simulation slave by variable name."""

    def __init__(self, path, tmp, name="x", version="fmi2"):
        self.md = read_model_description(path)
        d = extract(path, str(tmp / (name + version)))
        cls = FMU2Slave if version == "fmi2" else FMU3Slave
        self.f = cls(guid=self.md.guid, unzipDirectory=d, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.version = version
        self.f.instantiate()

    def init(self, **start):
        if self.version == "fmi2":
            self.f.setupExperiment(startTime=0.0)
            self.f.enterInitializationMode()
        else:
            self.f.enterInitializationMode(startTime=0.0)
        self.set(**start)
        self.f.exitInitializationMode()

    def set(self, **v):
        if v:
            names = list(v)
            setter = self.f.setReal if self.version == "fmi2" else self.f.setFloat64
            setter([self.vr[n] for n in names], [float(v[n]) for n in names])

    # FMU-state calls; fmpy spells them FMUstate (2.0) and FMUState (3.0).
    def save(self):
        return self.f.getFMUstate() if self.version == "fmi2" else self.f.getFMUState()

    def load(self, state):
        return self.f.setFMUstate(state) if self.version == "fmi2" else self.f.setFMUState(state)

    def serialize(self, state):
        return self.f.serializeFMUstate(state) if self.version == "fmi2" else self.f.serializeFMUState(state)

    def deserialize(self, blob):
        return self.f.deSerializeFMUstate(blob) if self.version == "fmi2" else self.f.deserializeFMUState(blob)

    def get(self, *names):
        getter = self.f.getReal if self.version == "fmi2" else self.f.getFloat64
        return getter([self.vr[n] for n in names])


def test_closed_loop_fmu_pair_and_cli_give_one_trajectory(fmus, tmp_path):
    steps = 1500  # 0.5 s
    closed = Slave(fmus["fmi2"]["HawkmothClosedLoop"], tmp_path, "closed")
    plant = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "plant")
    ctrl = Slave(fmus["fmi2"]["HawkmothController"], tmp_path, "ctrl")
    closed.init(u_ref=0.5)
    plant.init()
    ctrl.init(u_ref=0.5)
    xs_closed, xs_pair = [], []
    t = 0.0
    for k in range(steps):
        # Pair: measure, command, then step both.
        x = plant.get("u", "w", "theta", "q")
        ctrl.set(u=x[0], w=x[1], theta=x[2], q=x[3])
        cmd = ctrl.get("cmd_d_phi_0", "cmd_d_alpha_m", "cmd_d_alpha_0")
        plant.set(d_phi_0=cmd[0], d_alpha_m=cmd[1], d_alpha_0=cmd[2])
        plant.f.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        ctrl.f.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        closed.f.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        t = (k + 1) * H
        xs_pair.append(plant.get("u", "w", "theta", "q"))
        xs_closed.append(closed.get("u", "w", "theta", "q"))
    a, b = np.array(xs_closed), np.array(xs_pair)
    assert np.max(np.abs(a - b)) < 1e-9, np.max(np.abs(a - b))
    cli = subprocess.run(
        [HAWKMOTH, "scenario", "--command", "u=0.5", "--fidelity", "periodic", "--control-update", "step", "--duration", str(steps * H), "--decimate", "1", "--csv", "-"],
        capture_output=True, text=True,
    )
    assert cli.returncode == 4 and "NOT followed" in cli.stderr  # half a second is too short to settle
    cli = cli.stdout.splitlines()
    rows = np.array([[float(c) for c in l.split(",")] for l in cli[1:]])
    dev = a - np.array([0.0, 0.0, np.pi / 2, 0.0])
    assert np.max(np.abs(rows[1:, 1:5] - dev)) < 1e-9, np.max(np.abs(rows[1:, 1:5] - dev))
    assert np.mean(a[-300:, 0]) > 0.15  # half a second in, it is well on its way to 0.5 m/s
    for s in (closed, plant, ctrl):
        s.f.terminate()
        s.f.freeInstance()


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_state_save_restore_serialize_and_reset(fmus, tmp_path, version):
    s = Slave(fmus[version]["HawkmothClosedLoop"], tmp_path, "state", version)
    s.init(u_ref=0.3)
    dt = 0.001
    def run(t0, n):
        out = []
        for k in range(n):
            s.f.doStep(currentCommunicationPoint=t0 + k * dt, communicationStepSize=dt)
            out.append(s.get("u", "w", "theta", "q", "x_e", "cmd_d_alpha_m"))
        return np.array(out)
    first_1s = run(0.0, 1000)
    state = s.save()
    a = run(1.0, 1000)
    s.load(state)
    b = run(1.0, 1000)
    np.testing.assert_array_equal(a, b)
    blob = s.serialize(state)
    assert len(blob) > 0
    s.load(s.deserialize(blob))
    c = run(1.0, 1000)
    np.testing.assert_array_equal(a, c)
    # Forged blobs are refused when deserialised: a NaN time, a step counter of 2^64 - 1, u = 1e308, a
    # state of another length. The dynamic part: its length, then k, the state's length, the state, ...
    import struct
    slots = max(v.valueReference for v in s.md.modelVariables if v.name != "time") + 1
    dyn = 11 + 8 * (1 + slots)
    for offset, value in [(11, float("nan")), (dyn + 8, 2.0**64 - 1), (dyn + 24, 1e308), (dyn + 16, 5.0)]:
        forged = bytearray(blob)
        forged[offset:offset + 8] = struct.pack("<d", value)
        with pytest.raises(Exception):
            s.deserialize(bytes(forged))
    s.load(s.deserialize(blob))
    np.testing.assert_array_equal(a, run(1.0, 1000))
    s.f.reset()
    s.init(u_ref=0.3)
    np.testing.assert_array_equal(first_1s, run(0.0, 1000))
    s.f.terminate()
    s.f.freeInstance()


def test_bad_input_is_an_error_and_the_importer_lives(fmus, tmp_path):
    from fmpy.fmi1 import FMICallException

    # NaN and out-of-range parameters.
    s = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "bad1")
    s.f.setupExperiment(startTime=0.0)
    s.f.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.set(body_mass=float("nan"))
    s.set(body_mass=-1.0)  # finite, checked when the model is built
    with pytest.raises(FMICallException):
        s.f.exitInitializationMode()
    s.f.freeInstance()
    # doStep before initialisation, negative step, setting an output.
    s = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "bad2")
    with pytest.raises(FMICallException):
        s.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    s.init()
    with pytest.raises(FMICallException):
        s.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=-0.001)
    with pytest.raises(FMICallException):
        s.set(u=1.0)
    with pytest.raises(FMICallException):
        s.f.setReal([9999], [1.0])
    # A stroke command outside its domain fails the step, with the FMU in its error state.
    s.set(d_alpha_m=2.0)
    with pytest.raises(FMICallException):
        s.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    s.f.reset()
    s.init()
    s.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    # A huge communication step is refused at once instead of integrating for minutes.
    for huge in (1e6, 1e300):
        t0 = time.monotonic()
        with pytest.raises(FMICallException):
            s.f.doStep(currentCommunicationPoint=0.001, communicationStepSize=huge)
        assert time.monotonic() - t0 < 1.0
        s.f.reset()
        s.init()
        s.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    # A start time the wing phase cannot be computed at is refused at setup.
    late = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, "late")
    for start in (1e15, 1e300):
        with pytest.raises(FMICallException):
            late.f.setupExperiment(startTime=start)
    late.f.setupExperiment(startTime=10.0)
    late.f.enterInitializationMode()
    late.f.exitInitializationMode()
    late.f.doStep(currentCommunicationPoint=10.0, communicationStepSize=0.001)
    late.f.terminate()
    late.f.freeInstance()
    # A state taken from another FMU is refused, and the instance steps on unchanged.
    closed = Slave(fmus["fmi2"]["HawkmothClosedLoop"], tmp_path, "kind")
    closed.init()
    foreign = s.f.getFMUstate()
    with pytest.raises(FMICallException):
        closed.f.setFMUstate(foreign)
    closed.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    s.f.freeFMUstate(foreign)
    closed.f.terminate()
    closed.f.freeInstance()
    # NULL arrays straight through the C ABI.
    lib = s.f.dll
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    lib.fmi2GetReal.restype = ctypes.c_int
    assert lib.fmi2GetReal(s.f.component, None, 3, None) == 3  # fmi2Error
    assert lib.fmi2GetReal(None, None, 0, None) == 3
    s.f.terminate()
    s.f.freeInstance()
    # A wrong GUID: instantiation fails, nothing crashes.
    md = read_model_description(fmus["fmi2"]["HawkmothPlant"])
    d = extract(fmus["fmi2"]["HawkmothPlant"], str(tmp_path / "guid"))
    f = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="g")
    with pytest.raises(Exception):
        f.instantiate()
    # ... and the process still runs FMUs.
    r = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=0.1, output_interval=0.001)
    assert np.all(np.isfinite(r["u"]))


def test_an_off_grid_communication_point_is_exact_and_leaves_the_grid_alone(fmus, tmp_path):
    # trim = 1 starts on the averaged orbit, the same state at any steps_per_beat: a fine grid is then a
    # reference for the coarse one.
    def run(name, steps_per_beat, step, n):
        s = Slave(fmus["fmi2"]["HawkmothPlant"], tmp_path, name)
        s.f.setupExperiment(startTime=0.0)
        s.f.enterInitializationMode()
        s.f.setInteger([s.vr["trim"], s.vr["steps_per_beat"]], [1, steps_per_beat])
        s.f.exitInitializationMode()
        out = []
        for k in range(n):
            s.f.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            out.append(s.get("u", "w", "theta", "q"))
        s.f.terminate()
        s.f.freeInstance()
        return np.array(out)

    coarse = run("coarse", 100, 0.0005, 4)  # 1.5 grid steps per communication step
    fine = run("fine", 1200, 0.0005, 1)  # 18 grid steps: on its grid
    on_grid = run("grid", 100, 1 / 3000, 6)
    err = np.abs(coarse[0] - fine[0]).max()
    stale = np.abs(on_grid[0] - fine[0]).max()  # the last grid point before 0.0005 s, as before
    assert err < 1e-6 and stale > 1e-3, (err, stale)
    # At 0.002 s both coarse runs are on the grid again, bit for bit: the partial steps moved nothing.
    np.testing.assert_array_equal(coarse[3], on_grid[5])


def test_saturation_is_visible_and_the_beat_map_servo_recovers_from_it(fmus):
    # References u 0.5, w 0.3, then theta 0.2 (out of reach together), then all back to zero.
    dt = [("time", float), ("u_ref", float), ("w_ref", float), ("theta_ref", float)]
    sig = np.array([(0, 0.5, 0, 0), (5, 0.5, 0, 0), (5, 0.5, 0.3, 0), (10, 0.5, 0.3, 0), (10, 0.5, 0.3, 0.2),
                    (15, 0.5, 0.3, 0.2), (15, 0, 0, 0), (30, 0, 0, 0)], dtype=dt)
    # The thesis's continuous servo on the periodic model reaches its alpha_m limit (the lift peak) and stays:
    # the flag says so (the one warning it logs is checked in fmu/tests/saturation.rs: fmpy's `logger`
    # argument leaves a dangling global logger proxy behind that crashes later FMUs in the same process).
    r = simulate_fmu(fmus["fmi2"]["HawkmothClosedLoop"], stop_time=30, output_interval=0.01, input=sig,
                     start_values={"feedback": 1})
    t = r["time"]
    assert r["saturated"][t.searchsorted(14.9)] == 1.0 and r["saturated"][-1] == 1.0
    # The beat-map servo (the default) flies the same references within its limits and returns to hover.
    r = simulate_fmu(fmus["fmi2"]["HawkmothClosedLoop"], stop_time=30, output_interval=0.01, input=sig)
    late = r["time"] > 25
    assert np.all(r["saturated"] == 0.0)
    assert abs(np.mean(r["u"][late])) < 0.02 and abs(np.mean(r["w"][late])) < 0.02


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("model,start", [("HawkmothPlant", {"model": 1}), ("HawkmothPlant", {"model": 2}), ("HawkmothDrivenPlant", {})])
def test_model_exchange_with_cvode_matches_co_simulation(fmus, version, model, start):
    # CVode at a tight tolerance against the CS plant's RK4 at 400 steps per beat (its own error ~5e-8), 1 s.
    # At rtol 1e-10 CVode's own error on Model 2 reached 1.1e-6 of the state's range (its steps move with the
    # last bits of the start); at 1e-12 the three plants agree within 5e-7.
    sv = {**start, "steps_per_beat": 400}
    me = simulate_fmu(fmus[version][model], fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12,
                      stop_time=1.0, output_interval=1 / 3000, start_values=sv)
    cs = simulate_fmu(fmus[version][model], stop_time=1.0, output_interval=1 / 3000, start_values=sv)
    rel = {n: np.max(np.abs(me[n] - cs[n])) / np.max(np.abs(cs[n])) for n in ("u", "w", "theta", "q")}
    print(f"{version} {model} {start}: ME (CVode) against CS, relative to each state's range: "
          + ", ".join(f"{n} {v:.1e}" for n, v in rel.items()))
    assert max(rel.values()) < 1e-6, (model, start, rel)


def test_model_exchange_with_fmpys_euler_converges_at_first_order(fmus):
    sv = {"model": 2, "steps_per_beat": 400}
    cs = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=0.2, output_interval=1 / 3000, start_values=sv)
    errors = []
    for n in (30000, 120000):
        me = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], fmi_type="ModelExchange", solver="Euler", stop_time=0.2,
                          output_interval=1 / n, step_size=1 / n, start_values=sv)
        errors.append(np.max(np.abs(np.interp(cs["time"], me["time"], me["w"]) - cs["w"])))
    print(f"fmpy Euler at 1/30000 and 1/120000 s: w error {errors[0]:.2e}, {errors[1]:.2e}, ratio {errors[0] / errors[1]:.2f}")
    assert 3.0 < errors[0] / errors[1] < 5.0, errors  # a quarter of the step, a quarter of the error


def test_only_the_plants_offer_model_exchange(fmus):
    for version in ("fmi2", "fmi3"):
        for model in ("HawkmothController", "HawkmothClosedLoop"):
            assert read_model_description(fmus[version][model]).modelExchange is None
        for model in ("HawkmothPlant", "HawkmothDrivenPlant"):
            assert read_model_description(fmus[version][model]).modelExchange is not None


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_beat_mean_outputs_average_the_ripple_whatever_the_sampling(fmus, version):
    # Model 2 in the closed loop, a 0.3 m/s horizontal step: sampled once a beat, the instantaneous w aliases
    # the ripple; the beat mean is the mean of the grid's w over the last complete beat, at any sampling.
    sv = {"model": 2, "w_ref": 0.3}
    fine = simulate_fmu(fmus[version]["HawkmothClosedLoop"], stop_time=3.0, output_interval=H, start_values=sv,
                        output=["w", "w_beat_mean"])
    coarse = simulate_fmu(fmus[version]["HawkmothClosedLoop"], stop_time=3.0, output_interval=1 / 30, start_values=sv,
                          output=["w", "w_beat_mean"])
    k = np.searchsorted(fine["time"], 3.0 - 1e-9)  # t = 3 s, the end of beat 90
    beat = fine["w"][k - 99:k + 1]
    assert len(beat) == 100
    assert abs(fine["w_beat_mean"][k] - beat.mean()) < 1e-12, (fine["w_beat_mean"][k], beat.mean())
    assert abs(coarse["w_beat_mean"][-1] - fine["w_beat_mean"][k]) < 1e-12
    assert abs(coarse["w_beat_mean"][-1] - 0.3) < 0.01
    print(f"{version}: at 3 s w sampled once a beat {coarse['w'][-1]:+.4f} m/s, its beat mean {coarse['w_beat_mean'][-1]:+.4f}")


def test_beat_mean_outputs_in_model_exchange_agree_with_co_simulation(fmus):
    sv = {"model": 2, "steps_per_beat": 400}
    me = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                      stop_time=1.0, output_interval=1 / 3000, start_values=sv, output=["u_beat_mean", "w_beat_mean"])
    cs = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=1.0, output_interval=1 / 30, start_values=sv,
                      output=["u_beat_mean", "w_beat_mean"])
    for n in ("u_beat_mean", "w_beat_mean"):
        assert abs(me[n][-1] - cs[n][-1]) < 1e-4, (n, me[n][-1], cs[n][-1])
