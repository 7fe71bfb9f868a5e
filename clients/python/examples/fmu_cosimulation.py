"""Couple HawkmothPlant.fmu and HawkmothController.fmu in a fixed-step co-simulation loop written with
fmpy's FMU2Slave class: measure, command, step both. At a communication step equal to the plant's internal
step (1/3000 s at 30 Hz, 100 steps per beat) this is the closed-loop FMU and `hawkmoth scenario --fidelity
periodic`, to round-off: all three start on the exact hover orbit and fly the beat-map servo by default
(`feedback = 1` and `--feedback continuous --control-update step` are the thesis's servo).

    cargo xtask fmu
    python clients/python/examples/fmu_cosimulation.py
"""
import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

FMUS = "target/fmu/fmi2/"
H = 1.0 / 3000.0


def slave(name):
    path = FMUS + name + ".fmu"
    md = read_model_description(path)
    d = extract(path)
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return f, vr, d


plant, pv, pd = slave("HawkmothPlant")
ctrl, cv, cd = slave("HawkmothController")
ctrl.setReal([cv["w_ref"]], [0.3])  # a 0.3 m/s horizontal-speed command
plant.exitInitializationMode()
ctrl.exitInitializationMode()
states = ["u", "w", "theta", "q"]
cmds = ["phi_0", "alpha_m", "alpha_0"]
log = []
for k in range(int(3.0 / H)):
    x = plant.getReal([pv[n] for n in states])
    ctrl.setReal([cv[n] for n in states], x)
    cmd = ctrl.getReal([cv["cmd_d_" + n] for n in cmds])
    plant.setReal([pv["d_" + n] for n in cmds], cmd)
    plant.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    ctrl.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    log.append([(k + 1) * H, *x])
log = np.array(log)
print(f"w over the last 0.1 s: {np.mean(log[-300:, 2]):.3f} m/s (command 0.3)")
for f, d in ((plant, pd), (ctrl, cd)):
    f.terminate()
    f.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
