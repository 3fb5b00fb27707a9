#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""omnisim.fmu through FMPy (PyPI, tests/python/requirements.txt), against
`omnisim run` and `omnisim check` of the same scenarios:

    fmu_check.py ROOT OMNISIM FMU [TMPDIR]

- fmpy.validate_fmu finds no problem;
- paper_fig5's parameters as start values and the set-point (2, 0, 0) as an
  input give, through fmpy.simulate_fmu, every cell of `omnisim run`'s CSV
  (each output formatted as the CSV formats it, %.9g: the same bytes);
- command_sequence's [command] lines as a piecewise-constant input do too, in
  a co-simulation loop that sets the inputs of an instant before it reads the
  outputs there; fmpy.simulate_fmu with the same input agrees in every state
  column, and in the columns of the controller's tick (w_set, voltage, current)
  at every row but those of an input's change, where it reads the outputs
  before it sets the new input;
- every key `omnisim check` prints is a variable with its unit and default,
  but the keys of a batch run (listed, with why, in docs/fmu.md);
- the FMU state: got at 1 s, run to 2 s, set back, run to 2 s again: the same
  outputs; the same after a round trip through bytes, into another instance;
- two instances with other parameters, stepped in turns, each give its own run;
- a negative mass fails initialisation with omnisim check's message through the
  logger; a communication step that is not a multiple of sim.dt is refused
  with a message, and the FMU steps on after it;
- the binary rebuilt from the FMU's sources/ gives the same run.
Prints what it checked; exits 1 at the first difference.
"""
import contextlib
import csv
import ctypes
import io
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile

import numpy as np
import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi1 import calloc, free
from fmpy.validation import validate_fmu

# The keys of a batch run, not the model's: the importer owns the run's length
# and what it records, and CAN is omnisim serve's.
BATCH_KEYS = {"sim.duration", "output.interval", "output.plots", "output.field",
              "can.node", "can.period", "can.bus", "can.timeout"}
TICK_COLUMNS = ("w%d_set", "voltage%d", "current%d")


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def check_keys(omnisim, ini):
    """[(key, value text, unit)] that `omnisim check ini` prints (schedule lines left out)."""
    text = subprocess.run([omnisim, "check", ini], check=True, capture_output=True, text=True).stdout
    keys = []
    for line in text.splitlines():
        if line.startswith("#") or " = " not in line:
            continue
        key, rest = line.split(" = ", 1)
        if key.startswith("command.") and key[len("command."):].replace(".", "").isdigit():
            continue
        keys.append((key, rest))
    return keys


def split_unit(key, rest, variable):
    """The value's text and its unit, as check prints them ("0.001 s")."""
    if key == "friction.table":
        value, _, unit = rest.rpartition(" ")
        return value, unit
    parts = rest.split(" ", 1)
    return parts[0], parts[1] if len(parts) > 1 else ""


class Model:
    def __init__(self, path):
        self.path = path
        self.md = fmpy.read_model_description(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.unzipped = fmpy.extract(path)

    def start_values(self, omnisim, ini):
        """The scenario's parameters as start values, every one check prints."""
        values = {}
        for key, rest in check_keys(omnisim, ini):
            if key in BATCH_KEYS or key == "command.frame":
                continue
            v = self.vars.get(key)
            if v is None:
                fail(f"{key} (omnisim check) is not a variable of the FMU")
            text, _ = split_unit(key, rest, v)
            if v.type == "Real":
                values[key] = float(text)
            elif v.type == "Integer":
                values[key] = int(text)
            elif v.type == "Enumeration":
                values[key] = [i.name for i in v.declaredType.items].index(text) + 1
            else:
                values[key] = text
        return values

    def slave(self, name="omnisim", messages=None):
        callbacks = None
        if messages is not None:
            def logger(component, instance, status, category, message):
                messages.append(message.decode("utf-8"))
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(callbacks))
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipped,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate(callbacks=callbacks)
        fmu._omnisim_callbacks = callbacks  # kept alive with the instance
        return fmu

    def set(self, fmu, values):
        for key, value in values.items():
            v = self.vars[key]
            if v.type == "Real":
                fmu.setReal([v.valueReference], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                fmu.setInteger([v.valueReference], [int(value)])
            else:
                fmu.setString([v.valueReference], [value])

    def start(self, fmu, values, inputs):
        fmu.setupExperiment(startTime=0.0)
        self.set(fmu, values)
        fmu.enterInitializationMode()
        self.set(fmu, inputs)
        fmu.exitInitializationMode()

    def outputs(self, fmu, names):
        return fmu.getReal([self.vars[n].valueReference for n in names])


def simulate(*args, **kwargs):
    """fmpy.simulate_fmu, without its warning for each input the signal leaves at its start value."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        result = fmpy.simulate_fmu(*args, **kwargs)
    for line in printed.getvalue().splitlines():
        if not line.startswith("Warning: missing input for variable"):
            print(line)
    return result


def csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def columns(wheels):
    names = ["x", "y", "heading", "vx", "vy", "omega"]
    for i in range(1, wheels + 1):
        names += [h % i for h in ("w%d", "w%d_set", "slip%d", "force%d", "normal%d", "current%d", "voltage%d")]
    return names


def compare(label, rows, values, names, skip=lambda k, name: False, near=False):
    """Every cell of rows against values[k][name] formatted as the CSV does (%.9g), the same text; or,
    near, within 1e-9 of it (relative, or absolute about 0). Returns (cells compared, not the same text)."""
    if len(values) != len(rows):
        fail(f"{label}: {len(values)} samples against the CSV's {len(rows)} rows")
    cells = inexact = 0
    for k, row in enumerate(rows):
        for name in names:
            if skip(k, name):
                continue
            value = float(values[k][name])
            got = "%.9g" % value
            if got != row[name]:
                inexact += 1
                if not (near and abs(value - float(row[name])) <= 1e-9 * (1.0 + abs(float(row[name])))):
                    fail(f"{label}: t = {row['t']} s, {name}: the FMU gives {got}, omnisim run {row[name]}")
            cells += 1
    return cells, inexact


def run_scenario(omnisim, ini, out):
    subprocess.run([omnisim, "run", ini, "--no-plots", "-o", out], check=True, stdout=subprocess.DEVNULL)
    return csv_rows(os.path.join(out, os.path.splitext(os.path.basename(ini))[0] + ".csv"))


def check_paper(model, omnisim, root, tmp):
    ini = os.path.join(root, "scenarios/paper_fig5.ini")
    rows = run_scenario(omnisim, ini, tmp)
    names = columns(3)
    signal = np.array([(0.0, 2.0, 0.0, 0.0)],
                      dtype=[("time", np.float64), ("setpoint.vx", np.float64), ("setpoint.vy", np.float64),
                             ("setpoint.omega", np.float64)])
    result = simulate(model.path, start_time=0.0, stop_time=3.0, output_interval=0.001,
                               start_values=model.start_values(omnisim, ini), input=signal, output=names)
    cells, _ = compare("paper_fig5 through fmpy.simulate_fmu", rows, result, names)
    print(f"paper_fig5: fmpy.simulate_fmu gives omnisim run's CSV, all {cells} cells (%.9g, byte for byte)")
    return result


def command_schedule(ini):
    """[(time, vx, vy, omega)] of a scenario's [command] lines (frame local)."""
    events, section = [], None
    with open(ini) as f:
        for line in f:
            line = line.split(";")[0].strip()
            if line.startswith("["):
                section = line.strip("[]")
            elif section == "command" and "=" in line:
                key, value = (s.strip() for s in line.split("=", 1))
                if key.replace(".", "").isdigit():
                    events.append((float(key), *map(float, value.split())))
    return sorted(events)


def check_sequence(model, omnisim, root, tmp):
    ini = os.path.join(root, "scenarios/command_sequence.ini")
    rows = run_scenario(omnisim, ini, tmp)
    names = columns(3)
    events = command_schedule(ini)
    if len(events) < 3:
        fail("command_sequence.ini has fewer than three set-points")
    values = model.start_values(omnisim, ini)
    dt, steps = 0.001, len(rows) - 1
    inputs = ("setpoint.vx", "setpoint.vy", "setpoint.omega")

    # A co-simulation loop: the inputs of t, then the outputs at t, then the step.
    fmu = model.slave()
    model.start(fmu, values, dict(zip(inputs, events[0][1:])))
    samples = []
    for k in range(steps + 1):
        t = k * dt
        current = [e for e in events if e[0] <= t + 1e-9][-1]
        model.set(fmu, dict(zip(inputs, current[1:])))
        samples.append(dict(zip(names, model.outputs(fmu, names))))
        if k < steps:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
    fmu.terminate()
    fmu.freeInstance()
    cells, _ = compare("command_sequence, inputs set before the outputs are read", rows, samples, names)

    # fmpy.simulate_fmu with the schedule as a piecewise-constant signal.
    points = []
    for k, e in enumerate(events):
        if k > 0:
            points.append((e[0], *events[k - 1][1:]))
        points.append(e)
    points.append((steps * dt, *events[-1][1:]))
    signal = np.array(points, dtype=[("time", np.float64)] + [(n, np.float64) for n in inputs])
    result = simulate(model.path, start_time=0.0, stop_time=steps * dt, output_interval=dt,
                               start_values=values, input=signal, output=names)
    change_rows = {int(round(e[0] / dt)) for e in events[1:]}
    tick = {h % i for h in TICK_COLUMNS for i in (1, 2, 3)}
    # (fmpy interpolates its signal: a set-point may arrive a rounding away from the schedule's)
    more, inexact = compare("command_sequence through fmpy.simulate_fmu", rows, result, names,
                            skip=lambda k, name: k in change_rows and name in tick, near=True)
    print(f"command_sequence: {len(events)} set-points as inputs give omnisim run's CSV: all {cells} cells, "
          f"byte for byte, in a loop that sets them first; through fmpy.simulate_fmu {more} cells within 1e-9 "
          f"({inexact} not byte for byte; not the tick's columns at the {len(change_rows)} rows of a change, "
          f"which it reads before it sets the input)")


def check_every_key(model, omnisim, tmp):
    ini = os.path.join(tmp, "minimal.ini")
    with open(ini, "w") as f:
        f.write("[sim]\nduration = 1\n")
    printed, left = 0, set()
    for key, rest in check_keys(omnisim, ini):
        if key in BATCH_KEYS:
            left.add(key)
            continue
        v = model.vars.get(key)
        if v is None:
            fail(f"omnisim check prints {key}, and the FMU has no such variable")
        if v.causality != "parameter":
            fail(f"{key} is a {v.causality}, not a parameter")
        text, unit = split_unit(key, rest, v)
        if v.type == "Real":
            if (v.unit or "") != unit:
                fail(f"{key}: unit '{v.unit}' in the FMU, '{unit}' in omnisim check")
            start = float(v.start)
            if abs(start - float(text)) > 1e-6 * max(1.0, abs(float(text))):
                fail(f"{key}: start {start} in the FMU, default {text} in omnisim check")
        else:
            # FMI gives a unit to Real variables only: the others carry theirs in the description
            if unit and not (v.description or "").endswith(f"[{unit}]"):
                fail(f"{key}: the description '{v.description}' does not end with its unit [{unit}]")
            if v.type == "Enumeration":
                items = [i.name for i in v.declaredType.items]
                if items[int(v.start) - 1] != text:
                    fail(f"{key}: start {items[int(v.start) - 1]} in the FMU, default {text} in omnisim check")
            elif v.type == "Integer" and int(v.start) != int(text):
                fail(f"{key}: start {v.start} in the FMU, default {text} in omnisim check")
            elif v.type == "String" and v.start != text:
                fail(f"{key}: start '{v.start}' in the FMU, default '{text}' in omnisim check")
        printed += 1
    if left != BATCH_KEYS:
        fail(f"omnisim check no longer prints {sorted(BATCH_KEYS - left)}: update BATCH_KEYS and docs/fmu.md")
    print(f"omnisim check's {printed} model keys are FMU parameters with their units and defaults "
          f"(the {len(left)} batch keys are not: {', '.join(sorted(left))})")


def run_to(model, fmu, t0, t1, names, dt=0.001):
    out = []
    for k in range(int(round((t1 - t0) / dt))):
        fmu.doStep(currentCommunicationPoint=t0 + k * dt, communicationStepSize=dt)
        out.append(model.outputs(fmu, names))
    return out


def check_state(model, omnisim, root):
    ini = os.path.join(root, "scenarios/paper_fig5.ini")
    values, names = model.start_values(omnisim, ini), columns(3)
    inputs = {"setpoint.vx": 2.0}
    fmu = model.slave("first")
    model.start(fmu, values, inputs)
    run_to(model, fmu, 0.0, 1.0, names)
    state = fmu.getFMUstate()
    first = run_to(model, fmu, 1.0, 2.0, names)
    fmu.setFMUstate(state)
    again = run_to(model, fmu, 1.0, 2.0, names)
    if first != again:
        fail("the FMU state set back at 1 s does not give the same run to 2 s")
    data = fmu.serializeFMUstate(state)
    fmu.freeFMUstate(state)
    other = model.slave("second")
    model.start(other, {}, {})
    restored = other.deSerializeFMUstate(data)
    other.setFMUstate(restored)
    other.freeFMUstate(restored)
    from_bytes = run_to(model, other, 1.0, 2.0, names)
    if first != from_bytes:
        fail("the FMU state through bytes, into another instance, does not give the same run to 2 s")
    for f in (fmu, other):
        f.terminate()
        f.freeInstance()
    print(f"FMU state: set back at 1 s, the run to 2 s is the same ({len(first)} samples of {len(names)} "
          f"outputs); through {len(bytes(data))} bytes into another instance, the same")


def check_instances(model, omnisim, root):
    ini = os.path.join(root, "scenarios/paper_fig5.ini")
    base, names = model.start_values(omnisim, ini), columns(3)
    heavy = dict(base, **{"robot.mass": 25.0}, **{f"wheel.{i}.mu_max": 0.15 for i in (1, 2, 3)})
    runs = {}
    for label, values in (("paper", base), ("heavy", heavy)):
        fmu = model.slave(label)
        model.start(fmu, values, {"setpoint.vx": 2.0})
        runs[label] = run_to(model, fmu, 0.0, 1.0, names)
        fmu.terminate()
        fmu.freeInstance()
    if runs["paper"] == runs["heavy"]:
        fail("two parameter sets gave the same run: the comparison below could not tell instances apart")
    a, b = model.slave("a"), model.slave("b")
    model.start(a, base, {"setpoint.vx": 2.0})
    model.start(b, heavy, {"setpoint.vx": 2.0})
    turns = {"paper": [], "heavy": []}
    for k in range(1000):
        for fmu, label in ((a, "paper"), (b, "heavy")):
            fmu.doStep(currentCommunicationPoint=k * 0.001, communicationStepSize=0.001)
            turns[label].append(model.outputs(fmu, names))
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()
    for label in turns:
        if turns[label] != runs[label]:
            fail(f"instance '{label}', stepped in turns with another, differs from its run alone")
    print("two instances (paper; mass 25 kg, mu_max 0.15) stepped in turns: each its own run, 1000 steps")


def check_errors(model, omnisim, tmp):
    bad = os.path.join(tmp, "bad.ini")
    with open(bad, "w") as f:
        f.write("[sim]\nduration = 1\n[robot]\nmass = -5\n")
    check = subprocess.run([omnisim, "check", bad], capture_output=True, text=True)
    why = check.stderr.strip().split(": ", 2)[-1]  # "mass = -5: must be > 0 (...)" after FILE:LINE:
    messages = []
    fmu = model.slave("bad", messages)
    fmu.setupExperiment(startTime=0.0)
    model.set(fmu, {"robot.mass": -5.0})
    fmu.enterInitializationMode()
    try:
        fmu.exitInitializationMode()
        fail("fmi2ExitInitializationMode accepted robot.mass = -5")
    except fmpy.fmi1.FMICallException:
        pass
    if not any(why.split(": ", 1)[-1] in m and "robot.mass" in m for m in messages):
        fail(f"the logger did not get omnisim check's message '{why}': {messages}")
    fmu.freeInstance()
    print(f"robot.mass = -5: fmi2ExitInitializationMode returns fmi2Error, the logger says '{messages[-1]}'")

    messages = []
    fmu = model.slave("step", messages)
    model.start(fmu, {}, {"setpoint.vx": 1.0})
    try:
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0015)
        fail("fmi2DoStep accepted a communication step of 1.5 sim.dt")
    except fmpy.fmi1.FMICallException:
        pass
    if not any("not a multiple of sim.dt" in m for m in messages):
        fail(f"the logger did not say why the step was refused: {messages}")
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.002)
    x = model.outputs(fmu, ["vx"])[0]
    if not x > 0.0:
        fail("after a refused step the FMU did not step on")
    fmu.terminate()
    fmu.freeInstance()
    print(f"a step of 0.0015 s: refused, '{messages[-1]}'; the next, 0.002 s, runs (vx {x:.6f} m/s)")


def check_sources(model, omnisim, root, tmp, reference):
    folder = os.path.join(tmp, "rebuilt")
    with zipfile.ZipFile(model.path) as z:
        z.extractall(folder)
    sources = [os.path.join(folder, "sources", name) for name in model_source_files(model)]
    binary = os.path.join(folder, "binaries", "linux64", "omnisim.so")
    os.remove(binary)
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-I",
                    os.path.join(folder, "sources"), *sources, "-lm", "-o", binary], check=True)
    ini = os.path.join(root, "scenarios/paper_fig5.ini")
    names = columns(3)
    signal = np.array([(0.0, 2.0, 0.0, 0.0)],
                      dtype=[("time", np.float64), ("setpoint.vx", np.float64), ("setpoint.vy", np.float64),
                             ("setpoint.omega", np.float64)])
    result = simulate(folder, start_time=0.0, stop_time=3.0, output_interval=0.001,
                               start_values=model.start_values(omnisim, ini), input=signal, output=names)
    for name in names:
        if not np.array_equal(result[name], reference[name]):
            fail(f"the binary built from sources/ gives another {name}")
    print(f"sources/: {len(sources)} C files build with `{cc} -std=c99 -shared -fPIC -I sources`, and the "
          f"binary gives the same paper_fig5 run")


def model_source_files(model):
    """The C files modelDescription.xml lists under SourceFiles."""
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(model.path) as z:
        tree = ET.fromstring(z.read("modelDescription.xml"))
    return [f.get("name") for f in tree.iter("File")]


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit("usage: fmu_check.py ROOT OMNISIM FMU [TMPDIR]")
    root, omnisim, path = sys.argv[1:4]
    tmp = sys.argv[4] if len(sys.argv) == 5 else tempfile.mkdtemp(prefix="omnisim-fmu-")
    problems = validate_fmu(path)
    if problems:
        fail("fmpy.validate_fmu: " + "; ".join(problems))
    print(f"fmpy {fmpy.__version__}: validate_fmu finds no problem in {os.path.basename(path)}")
    model = Model(path)
    reference = check_paper(model, omnisim, root, tmp)
    check_sequence(model, omnisim, root, tmp)
    check_every_key(model, omnisim, tmp)
    check_state(model, omnisim, root)
    check_instances(model, omnisim, root)
    check_errors(model, omnisim, tmp)
    check_sources(model, omnisim, root, tmp, reference)
    shutil.rmtree(model.unzipped, ignore_errors=True)
    print("fmu_check: all passed")


if __name__ == "__main__":
    main()
