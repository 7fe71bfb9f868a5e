"""The plant FMUs' directional derivatives (exact, dual numbers through the model's equations) against central
differences of the FMUs' own derivatives and outputs, and, averaged over a beat at the averaged trim, against
the averaged linearisation of the CLI."""
import ctypes
import json
import os
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model

from conftest import HAWKMOTH

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


@pytest.fixture(scope="module")
def fmus():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, capture_output=True, timeout=900)
    return {v: {m: os.path.join(ROOT, "target", "fmu", v, f"{m}.fmu") for m in ("HawkmothPlant", "HawkmothDrivenPlant", "HawkmothClosedLoop")}
            for v in ("fmi2", "fmi3")}


class Exchange:
    """A model-exchange instance in continuous-time mode, by variable name."""

    def __init__(self, path, tmp, version, **start):
        self.md = read_model_description(path)
        self.version = version
        d = extract(path, str(tmp / f"me-{version}-{os.path.basename(path)}"))
        cls = FMU2Model if version == "fmi2" else FMU3Model
        self.f = cls(guid=self.md.guid, unzipDirectory=d, modelIdentifier=self.md.modelExchange.modelIdentifier,
                     instanceName="me")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.states = [d.variable.derivative.valueReference for d in self.md.derivatives]
        self.ders = [d.variable.valueReference for d in self.md.derivatives]
        self.outputs = [o.variable.valueReference for o in self.md.outputs]
        self.inputs = [v.valueReference for v in self.md.modelVariables if v.causality == "input"]
        self.n = len(self.states)
        self.f.instantiate()
        if version == "fmi2":
            self.f.setupExperiment(startTime=0.0)
            self.f.enterInitializationMode()
        else:
            self.f.enterInitializationMode(startTime=0.0)
        for name, value in start.items():
            if isinstance(value, int):
                (self.f.setInteger if version == "fmi2" else self.f.setInt32)([self.vr[name]], [value])
            else:
                self.set([self.vr[name]], [value])
        self.f.exitInitializationMode()
        if version == "fmi2":
            self.f.newDiscreteStates()
        else:
            self.f.updateDiscreteStates()
        self.f.enterContinuousTimeMode()

    def set(self, vrs, values):
        (self.f.setReal if self.version == "fmi2" else self.f.setFloat64)(list(vrs), [float(v) for v in values])

    def get(self, vrs):
        return np.array((self.f.getReal if self.version == "fmi2" else self.f.getFloat64)(list(vrs)))

    def x(self):
        buf = (ctypes.c_double * self.n)()
        self.f.getContinuousStates(buf, self.n)
        return np.array(buf[:])

    def set_x(self, x):
        self.f.setContinuousStates((ctypes.c_double * self.n)(*x), self.n)

    def derivatives(self):
        buf = (ctypes.c_double * self.n)()
        (self.f.getDerivatives if self.version == "fmi2" else self.f.getContinuousStateDerivatives)(buf, self.n)
        return np.array(buf[:])

    def unknowns(self):
        """The state derivatives, then the outputs, as the FMU computes them now."""
        return np.concatenate([self.derivatives(), self.get(self.outputs)])

    def directional(self, known, seed=1.0):
        return np.array(self.f.getDirectionalDerivative(self.ders + self.outputs, [known], [seed]))

    def jacobian(self, knowns):
        return np.column_stack([self.directional(k) for k in knowns])


CASES = [("HawkmothPlant", {"model": 1}), ("HawkmothPlant", {"model": 2}), ("HawkmothDrivenPlant", {})]


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("model,start", CASES)
def test_directional_derivatives_match_central_differences(fmus, tmp_path, version, model, start):
    me = Exchange(fmus[version][model], tmp_path, version, **start)
    x0 = me.x()
    worst = 0.0
    for t in np.array([0.013, 0.21, 0.38, 0.55, 0.83]) / 30.0:
        me.f.setTime(t)
        # Off the orbit, and inputs off zero, so that no entry vanishes by symmetry.
        x = x0 + 0.01 * np.arange(1, me.n + 1)
        u = np.array([1e-5 if v.name == "d_hinge_torque" else 0.02
                      for v in me.md.modelVariables if v.causality == "input"])
        me.set_x(x)
        me.set(me.inputs, u)
        for k in me.states + me.inputs:
            exact = me.directional(k)
            is_state = k in me.states
            v0 = x[me.states.index(k)] if is_state else u[me.inputs.index(k)]
            h = 1e-6 * (1.0 + abs(v0))

            def at(value):
                if is_state:
                    xs = x.copy()
                    xs[me.states.index(k)] = value
                    me.set_x(xs)
                else:
                    me.set([k], [value])
                y = me.unknowns()
                me.set_x(x)
                me.set(me.inputs, u)
                return y

            fd = (at(v0 + h) - at(v0 - h)) / (2 * h)
            scale = max(np.max(np.abs(fd)), 1e-12)
            err = np.max(np.abs(exact - fd)) / scale
            worst = max(worst, err)
            assert err < 1e-6, (model, start, t, k, exact, fd)
    print(f"{version} {model} {start}: directional derivatives against central differences, worst {worst:.1e} "
          f"of each column's largest entry ({len(me.states) + len(me.inputs)} knowns x {len(me.ders) + len(me.outputs)} unknowns, 5 times)")


def test_averaged_over_a_beat_at_the_trim_they_are_the_averaged_linearisation(fmus, tmp_path):
    # Model 1 at the averaged trim (trim = 1): the beat mean of the exact Jacobian of the time-periodic field at
    # the fixed trim state is the Jacobian of the averaged field, which `hawkmoth linearize` differentiates.
    lin = json.loads(subprocess.run([HAWKMOTH, "linearize", "--model", "m1", "--json"], check=True,
                                    capture_output=True, text=True).stdout)
    # The FMU's inputs are the stroke deviations, then the wind: B beside the wind columns B_wind.
    a_cli, b_cli = np.array(lin["A"]), np.hstack([lin["B"], lin["B_wind"]])
    me = Exchange(fmus["fmi2"]["HawkmothPlant"], tmp_path, "fmi2", model=1, trim=1)
    n_body = 4
    x = np.zeros(me.n)
    x[2] = np.pi / 2  # theta at hover; u = w = q = 0
    me.set_x(x)
    knowns = me.states[:n_body] + me.inputs
    samples = 240
    jac = np.zeros((n_body, len(knowns)))
    for j in range(samples):
        me.f.setTime(j / samples / 30.0)
        jac += me.jacobian(knowns)[:n_body] / samples
    a, b = jac[:, :n_body], jac[:, n_body:]
    rel_a = np.max(np.abs(a - a_cli)) / np.max(np.abs(a_cli))
    rel_b = np.max(np.abs(b - b_cli)) / np.max(np.abs(b_cli))
    print(f"beat-averaged FMU Jacobian against `hawkmoth linearize --model m1`: A {rel_a:.1e}, [B, B_wind] {rel_b:.1e} "
          f"of the largest entry ({samples} samples per beat)")
    assert rel_a < 1e-6 and rel_b < 1e-6, (a, a_cli, b, b_cli)


def test_co_simulation_gives_output_sensitivities_to_inputs_and_refuses_state_knowns(fmus, tmp_path):
    path = fmus["fmi2"]["HawkmothPlant"]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, str(tmp_path / "cs")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.doStep(0.0, 0.01)
    # The aerodynamic force responds to the pitch magnitude at once (direct feedthrough); the state does not.
    dz, du = f.getDirectionalDerivative([vr["Z"], vr["u"]], [vr["d_alpha_m"]], [1.0])
    # The same sensitivity from model exchange at the communication point's time and state.
    me = Exchange(path, tmp_path, "fmi2")
    me.f.setTime(0.01)
    me.set_x(f.getReal([vr[n] for n in ("u", "w", "theta", "q", "x_e", "z_e")]))
    dz_me = me.f.getDirectionalDerivative([vr["Z"]], [vr["d_alpha_m"]], [1.0])[0]
    assert du == 0.0 and dz != 0.0 and dz == pytest.approx(dz_me, rel=1e-12)
    for knowns in ([vr["u"]], [vr["body_mass"]]):  # a state (co-simulation hides them), a parameter
        with pytest.raises(Exception):
            f.getDirectionalDerivative([vr["Z"]], knowns, [1.0])
    assert f.getReal([vr["Z"]])  # the instance lives on
    f.terminate()
    f.freeInstance()


def test_only_the_plants_claim_directional_derivatives(fmus):
    import re
    import zipfile

    for version, attr in (("fmi2", "providesDirectionalDerivative"), ("fmi3", "providesDirectionalDerivatives")):
        for model, claims in (("HawkmothPlant", 2), ("HawkmothDrivenPlant", 2), ("HawkmothClosedLoop", 0)):
            xml = zipfile.ZipFile(fmus[version][model]).read("modelDescription.xml").decode()
            # Model exchange and co-simulation both, for the plants (fmpy reads only the FMI 2.0 spelling).
            assert len(re.findall(rf'\b{attr}="true"', xml)) == claims, (version, model)
