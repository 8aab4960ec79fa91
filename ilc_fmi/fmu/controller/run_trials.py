"""N trials of the learning controller FMU (ilc_controller.fmu or ilc_controller_native.fmu) controlling the
arm's plant FMU (the iiwa's: iiwa14.fmu), in fmpy.

    python run_trials.py ilc_controller.fmu iiwa14.fmu [trials] [step]

Trial k runs with trial = k, memory_in = the memory trial k - 1 wrote, memory_out = the one
for trial k + 1 (files in the working directory); both FMUs are reset between trials.
"""

import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

controller_fmu, plant_fmu = sys.argv[1], sys.argv[2]
trials = int(sys.argv[3]) if len(sys.argv) > 3 else 4
units = {}
for name, path in (("controller", controller_fmu), ("plant", plant_fmu)):
    md, unzipped = read_model_description(path), extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate(loggingOn=name == "controller")  # its error messages reach the log only with logging on
    units[name] = fmu, {v.name: v.valueReference for v in md.modelVariables}, md, unzipped
controller, c_vr, c_md, c_dir = units["controller"]
plant, p_vr, _, p_dir = units["plant"]
n_joints = len([name for name in c_vr if name.startswith("q[")])

# Any fixed step will do (the controller resamples its reference); the default is the reference's own.
step = float(sys.argv[4]) if len(sys.argv) > 4 else float(c_md.defaultExperiment.stepSize)
steps = int(float(c_md.defaultExperiment.stopTime) / step + 1e-6)


def joints(vr, stem):
    return [vr[f"{stem}[{i}]"] for i in range(1, n_joints + 1)]


# Start the arm on the reference (its first row, bundled in the controller); the plant carries the rest of its
# arm file (armature, friction), which the controller's nominal model does not know: learning makes up for it.
q_d0 = np.loadtxt(f"{c_dir}/resources/reference.csv", delimiter=",", skiprows=1, max_rows=1)[1:n_joints + 1]
start = dict(zip(joints(p_vr, "q0"), q_d0))
measured, torque = joints(p_vr, "q") + joints(p_vr, "qd"), joints(p_vr, "tau")
inputs, output, error = joints(c_vr, "q") + joints(c_vr, "qd"), joints(c_vr, "tau"), joints(c_vr, "e")

for k in range(trials):
    if k > 0:
        controller.reset()
        plant.reset()
    for fmu in (controller, plant):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    plant.setReal(list(start), list(start.values()))
    controller.setInteger([c_vr["trial"]], [k])
    controller.setString([c_vr["memory_in"], c_vr["memory_out"]],
                         [f"tau_ilc_{k}.npy" if k > 0 else "", f"tau_ilc_{k + 1}.npy"])
    controller.setReal(inputs, plant.getReal(measured))
    plant.exitInitializationMode()
    controller.exitInitializationMode()  # sample 0: the torque for the first interval
    plant.setReal(torque, controller.getReal(output))
    e = []
    for n in range(steps):  # both step from the values at t_n, then exchange (Jacobi)
        plant.doStep(n * step, step)
        controller.doStep(n * step, step)
        e.append(controller.getReal(error))  # sample n: e = q_d(t_n) - q(t_n)
        plant.setReal(torque, controller.getReal(output))
        controller.setReal(inputs, plant.getReal(measured))
    controller.terminate()  # computes the last sample and writes tau_ilc_{k+1}.npy
    plant.terminate()
    e = np.degrees(np.abs(e))
    print(f"trial {k}: max |e| {e.max():.4f} deg (joint {e.max(axis=0).argmax() + 1}), "
          f"RMS {np.sqrt(np.mean(e**2)):.4f} deg")

for fmu in (controller, plant):
    fmu.freeInstance()
