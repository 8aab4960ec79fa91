"""documentation/index.html of ilc_controller.fmu: what the controller does and how to run its trials.

Written for the user of the FMU, who may never see this repository. The fmpy example is the file
`run_trials.py` beside this module: it is shown in the page and packed as documentation/run_trials.py,
and a test runs that packed file, so the page shows exactly what was run.
"""

import html
import math
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import pythonfmu

from .. import binary_floor
from ..html_contents import contents_list

RUN_TRIALS = Path(__file__).with_name("run_trials.py")

STYLE = """body { font-family: sans-serif; max-width: 60em; margin: 2em auto; line-height: 1.45; }
table { border-collapse: collapse; font-size: 90%; }
td, th { border: 1px solid #bbb; padding: 0.15em 0.5em; text-align: left; vertical-align: top; }
code, pre { background: #f4f4f4; }
pre { padding: 0.6em; overflow-x: auto; }
.tested { color: #060; font-weight: bold; }
.untested { color: #a40; font-weight: bold; }"""

LAW = """tau       = tau_ilc + tau_id + tau_fb                          (3)
tau_id    = rnea(q_d, qd_d, qdd_d; nominal.*)                  (4)  the same in every trial
tau_fb    = Kp e + Kd de,   e = q_d - q,   de = qd_d - qd        (5)
tau_ilc'  = tau_ilc + gamma tau_fb                             (6)  tau_ilc = 0 in trial 0"""

# docs/fmus.md shows the same lines; a test checks that they agree and runs them.
C_HOST_RECIPE = "\n".join([
    "PY=python3  # the Python with numpy, scipy and casadi",
    'export LD_PRELOAD="$("$PY" -c \'import sysconfig as c; print(c.get_config_var("LIBDIR") + "/" + '
    'c.get_config_var("LDLIBRARY"))\')"',
    'export PYTHONHOME="$("$PY" -c \'import sys; print(sys.base_prefix)\')"',
    'export PYTHONPATH="$("$PY" -c \'import os, site; print(os.pathsep.join(site.getsitepackages()))\')"',
])

_SIMULINK = """% N trials of {fmu} against {plant}.fmu in Simulink, at a fixed step of 1 ms.
{host}N = 4;
mdl = 'ilc_trials';
new_system(mdl);
set_param(mdl, 'SolverType', 'Fixed-step', 'FixedStep', '1e-3', 'StopTime', '9.8');
{out_of_process}add_block('simulink_extras/FMU Import/FMU', [mdl '/controller'], 'FMUName', '{fmu}');
add_block('simulink_extras/FMU Import/FMU', [mdl '/plant'], 'FMUName', '{plant}.fmu');
% Ports follow the model descriptions: plant outputs q[1..{n}], qd[1..{n}] -> controller inputs 1..{n2},
% controller outputs tau[1..{n}] (its first {n}) -> plant inputs 1..{n}.
for i = 1:{n2}
    add_line(mdl, sprintf('plant/%d', i), sprintf('controller/%d', i));
end
for i = 1:{n}
    add_line(mdl, sprintf('controller/%d', i), sprintf('plant/%d', i));
end
% Start the arm on the reference: set q0[i] of the plant to q_d(0) (this page, "Starting on the reference").
for k = 0:N-1
    set_param([mdl '/controller'], 'trial', num2str(k));
    if k == 0, memory_in = ''; else, memory_in = sprintf('tau_ilc_%d.npy', k); end
    set_param([mdl '/controller'], 'memory_in', ['\'\'' memory_in '\'\'']);
    set_param([mdl '/controller'], 'memory_out', sprintf('''tau_ilc_%d.npy''', k + 1));
    sim(mdl);  % each run instantiates the FMU again; terminate writes tau_ilc_<k+1>.npy
end"""


@dataclass(frozen=True)
class ArmFacts:
    """What the pages say of the arm a controller FMU was built for."""

    plant: str  # the plant FMU's model identifier (iiwa14)
    title: str
    n: int  # joints


def arm_facts(arm) -> ArmFacts:
    return ArmFacts(arm.name, arm.title, arm.n)


def simulink_script(fmu, python_host, facts):
    """The Simulink sketch for the controller FMU `fmu` of the arm `facts`; `python_host`: the FMU needs Python
    (pythonfmu)."""
    host = ("% Both FMUs in the current folder; MATLAB started where the Python with numpy, scipy and casadi\n"
            "% is on PATH (Windows) or preloaded (Linux, see \"What the host needs\").\n" if python_host
            else "% Both FMUs in the current folder.\n")
    out_of_process = ("% pythonfmu FMUs have crashed MATLAB on a second run in the same process "
                      "(pythonfmu issue #222):\n"
                      "set_param(mdl, 'DebugExecutionForFMUViaOutOfProcess', 'on');\n" if python_host else "")
    return _SIMULINK.format(fmu=fmu, host=host, out_of_process=out_of_process, plant=facts.plant, n=facts.n,
                            n2=2 * facts.n)

_MODELICA = """model IlcTrial "One trial of the imported controller around the imported arm"
  parameter Integer k = 0 "Trial index; simulate with k = 0, 1, 2, ...";
  // Names as a tool's FMU import creates them (here: {block}, {plant}_fmu); adapt to yours.
  {block} controller(
    trial = k,
    memory_in = if k == 0 then "" else "tau_ilc_" + String(k) + ".npy",
    memory_out = "tau_ilc_" + String(k + 1) + ".npy");
  {plant}_fmu plant(q0 = {{...}} "the reference's first row");
equation
  connect(plant.q, controller.q);
  connect(plant.qd, controller.qd);
  connect(controller.tau, plant.tau);
end IlcTrial;

// OpenModelica script (.mos): N = 4 trials at a 1 ms communication step
for k in 0:3 loop
  simulate(IlcTrial, stopTime = 9.8, numberOfIntervals = 9800, simflags = "-override=k=" + String(k));
end for;"""


def modelica_recipe(model_identifier, facts):
    """How to run trials in a Modelica tool, the same for both controller FMUs but for the model identifier."""
    return f"""<h4>A Modelica tool &mdash; {UNTESTED}</h4>
<p>Import both FMUs (Dymola: File &gt; Import &gt; FMU; OpenModelica: <code>importFMU</code>), connect
them in a small model and simulate it once per trial with the trial index as a parameter. The names of
the imported blocks and whether their string parameters can be set this way depend on the tool.</p>
{pre(_MODELICA.format(block=f"{model_identifier}_fmu", plant=facts.plant))}"""


def pre(text):
    return f"<pre>{html.escape(text)}</pre>"


LAW_SECTION = f"""<h2 id="law">What the controller does</h2>
<p>In trial k, at every sample n of the reference (q_d, qd_d, qdd_d), from the measurement (q, qd):</p>
{pre(LAW)}
<ul>
<li><b>tau_id</b>, the feedforward from the controller's own model of the arm: recursive Newton&ndash;Euler
inverse dynamics of the reference with the nominal parameters <code>nominal.*</code> (by default the
Drake rigid-body set, without drive inertia or friction). It is computed once per trial, for the whole
reference.</li>
<li><b>tau_fb</b>, PD feedback with per-joint gains <b>Kp</b> (<code>Kp[i]</code>, N.m/rad) and
<b>Kd</b> (<code>Kd[i]</code>, N.m.s/rad).</li>
<li><b>tau_ilc</b>, the learned feedforward: zero in trial 0; in trial k the array the previous trial
wrote, tau_ilc + <b>gamma</b> tau_fb at every sample (<code>gamma</code>, times
<code>gamma_weight[i]</code> per joint, 1 by default). What the model gets wrong and repeats from trial
to trial (missing drive inertia, friction, a payload, an initial offset) moves from the feedback into
tau_ilc; what differs between trials (noise, a shaking base) cannot be learned.</li>
<li>Options, off by default: <code>q_filter_cutoff</code> (Hz) low-pass filters the update forwards and
backwards (a zero-phase Q-filter, against noise piling up over trials); <code>tau_saturation</code>
clips tau at &plusmn;<code>tau_max[i]</code> and does not learn where it clipped.</li>
<li><code>law</code> = <code>"norm-optimal"</code> (instead of <code>"pd"</code>) learns by the norm-optimal
law: each update is the change of tau_ilc that minimises the next trial's tracking error weighted by
<code>norm_optimal_qe[i]</code> plus the change itself weighted by <code>norm_optimal_r[i]</code>
&times; <code>norm_optimal_qe[i]</code> / Kp[i]&sup2;, predicted by the controller's model of its own loop:
the nominal model linearised along the reference (plus <code>norm_optimal_armature[i]</code> on the
mass matrix's diagonal), the PD on the measured velocity or, with
<code>norm_optimal_velocity_from_position</code>, on the backward difference of q, one sample of
computation delay and <code>learning_shift</code> &minus; 2 of communication delay, and with
<code>norm_optimal_settled_start</code> a start that settles where tau_ilc[0] holds the arm. Solved by a
Riccati recursion over the trial; the same Q-filter, saturation rule and bounds apply; gamma is not
used. With r = 0.1 (the default) each update removes about 90 % of the repetitive error the model
sees at low frequencies.</li>
</ul>
<p>Outputs for inspection: <code>tau_id</code>, <code>tau_fb</code>, <code>tau_ilc</code> and the
tracking error <code>e</code> = q_d &minus; q of the sample computed last.</p>"""


def variables_table(model_description):
    """The variable table; the 99 nominal.* parameters folded away under their own heading."""
    rows, nominal = [], []
    for v in ElementTree.fromstring(model_description).iter("ScalarVariable"):
        typed = next(iter(v))
        cells = (v.get("name"), v.get("causality"), typed.tag, typed.get("unit", ""), typed.get("start", ""),
                 v.get("description", ""))
        row = "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>"
        (nominal if v.get("name").startswith("nominal.") else rows).append(row)
    head = "<tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>"
    return (f"<table>\n{head}\n" + "\n".join(rows) + "\n</table>\n"
            f"<details><summary>The {len(nominal)} parameters of the nominal model, nominal.*</summary>\n"
            f"<table>\n{head}\n" + "\n".join(nominal) + "\n</table>\n</details>")


# The page's sections in order, "Use" first (id, title, level): the contents list links them.
SECTIONS = (("use", "Use", 2), ("start", "Starting on the reference", 3), ("host", "What the host needs", 3),
            ("trials", "Running N trials", 3), ("law", "What the controller does", 2),
            ("time", "Time, steps and the reference", 2), ("loop", "The trial loop, step by step", 2),
            ("variables", "Variables", 2))


def contents():
    return contents_list(SECTIONS)


def reference_start(model_description, facts):
    """"Starting on the reference": the reference's first sample, which the inputs q, qd start at."""
    starts = {v.get("name"): float(next(iter(v)).get("start"))
              for v in ElementTree.fromstring(model_description).iter("ScalarVariable")
              if v.get("causality") == "input"}
    joints = range(1, sum(name.startswith("q[") for name in starts) + 1)
    rows = "\n".join(f"<tr><td>{i}</td><td>{starts[f'q[{i}]']:.9g}</td><td>{math.degrees(starts[f'q[{i}]']):.4f}"
                     f"</td><td>{starts[f'qd[{i}]']:.9g}</td></tr>" for i in joints)
    return f"""<h3 id="start">Starting on the reference</h3>
<p>A trial starts where the bundled reference starts. Its first sample, q_d(0) and qd_d(0), is also the
start value of the inputs <code>q</code>, <code>qd</code>: set the arm's initial state to it (the plant FMU
<code>{facts.plant}.fmu</code>: <code>q0[i]</code>, <code>qd0[i]</code>; its own default is its home posture).</p>
<table>
<tr><th>joint</th><th>q_d(0) (rad)</th><th>q_d(0) (deg)</th><th>qd_d(0) (rad/s)</th></tr>
{rows}
</table>
<p>The settled start &mdash; where the arm rests before the trial while this controller holds q_d(0) &mdash;
is q_d(0) itself at rest with both FMUs at their start values (the controller's model is then the arm's).
A scenario whose arm differs from the model settles elsewhere: <code>ilc-fmi show SCENARIO</code> prints
its q_d(0), qd_d(0) and settled q0.</p>"""


TESTED = '<span class="tested">Tested</span>'
UNTESTED = '<span class="untested">Not tested</span>'


def heading(model_identifier, facts):
    """The page's title and first sentences, the same for both controller FMUs; the caller ends the sentence
    (how the law is implemented)."""
    return f"""<h1>{model_identifier} &mdash; learning feedforward controller for the {html.escape(facts.title)}</h1>
<p>An FMI 2.0 Co-Simulation FMU that makes the {facts.n}-joint arm follow a joint trajectory better from one
trial to the next. It measures the arm (inputs <code>q</code>, <code>qd</code>) and commands joint
torques (output <code>tau</code>), and it hands what it learned in one trial to the next in a file.
It is the controller of <i>Feedforward Enhancement through Iterative Learning Control for Robotic
Manipulator</i> (Liu, Wang, Li, Ratchev),"""


def reference_and_sampling(dt, duration, n):
    """The first items of "Time, steps and the reference", the same for both controller FMUs."""
    return f"""<li>The reference is <code>resources/reference.csv</code> in the FMU ({round(duration / dt) + 1} samples,
{duration:g} s, every {dt!r} s), or the CSV file named by the parameter <code>reference</code> (header
<code>time,q_d[1],...,q_d[{n}],qd_d[1],...,qdd_d[{n}]</code>, SI units, equally spaced from 0).</li>
<li>Each <code>fmi2DoStep(t_n, h)</code> computes sample n from the inputs set before it (the
measurement at t_n) and sets the outputs, which the arm applies during the next interval: one sample
of computation delay, like a real sampled controller. Leaving initialization mode computes sample 0,
so the first interval has a torque; so does reading an output during initialization mode (the outputs
are initial unknowns), from the parameters and inputs set until then, the values the first step at
t = 0 gives; <code>fmi2Terminate</code> computes the last sample if no step
did.</li>"""


def trial_loop(parameters, failure, early_end, n):
    """"The trial loop, step by step" and the memory's format, the same for both controller FMUs but for when
    parameters can be set, how a failed initialization ends and what an early fmi2Terminate returns (HTML
    fragments)."""
    return f"""<h2 id="loop">The trial loop, step by step</h2>
<ol>
<li>Instantiate the FMU (with logging on, so that its error messages reach you).</li>
<li>Trial k = 0, 1, 2, &hellip;: <code>fmi2SetupExperiment</code>, <code>fmi2EnterInitializationMode</code>;
set the parameters: <code>trial</code> = k; <code>memory_in</code> = the file trial k &minus; 1 wrote
(ignored in trial 0, which learns from nothing); <code>memory_out</code> = the file for trial k + 1
(empty: none is written); gains and options if not the defaults; the inputs q, qd from the arm at
t = 0. {parameters} A host that sets no input during initialization gets the inputs' start values,
the bundled reference's first sample q_d(0), qd_d(0): its first output is then tau_id(0), as for an
arm exactly on the reference (with another <code>reference</code> file, set the inputs).</li>
<li><code>fmi2ExitInitializationMode</code>: the reference, tau_id and the memory are loaded
{failure}, sample 0 is computed; pass <code>tau</code> to the arm.</li>
<li>For n = 0 &hellip; N &minus; 2: <code>fmi2DoStep(n h, h)</code>, pass the outputs to the arm and the
arm's q, qd at t_n+1 to the inputs. A step computes its sample from the inputs set before it: setting
an input at a communication point moves no output until the next step (the model description says so:
the outputs have no dependencies), so the loop with the arm has no algebraic loop. Within a step
q[i] acts on tau[i], tau_fb[i] and e[i] only, qd[i] on tau[i] and tau_fb[i] only.</li>
<li><code>fmi2Terminate</code>: computes the last sample and writes <code>memory_out</code> (only when
every sample was computed, atomically). A run stopped before its end (a user ending a simulation)
is no error: the memory is not written, the previous one stays intact, and the FMU logs a warning
naming the samples not computed; {early_end}.</li>
<li><code>fmi2Reset</code> (every variable back to its start value) or a new instance, then the next trial.</li>
</ol>
<p>The learning memory is a NumPy <code>.npy</code> file, float64, shape (N, {n}): row n is tau_ilc in
N.m at sample n of the trial's grid, column i is joint i + 1 (<code>numpy.load</code> reads it).
A memory from another step size has another N and is refused at the first step, with a message
naming both grids: start again from trial 0 with the new step.</p>"""


def _pythonfmu_binary(platform, name) -> bytes:
    return (Path(pythonfmu.__file__).parent / "resources" / "binaries" / platform / name).read_bytes()


def _pythonfmu_linux_needs() -> str:
    """What pythonfmu's Linux binary needs, as its symbol versions say: 'glibc 2.32 or newer and ... GLIBCXX_3.4.30'."""
    floors = binary_floor.version_floors(_pythonfmu_binary("linux64", "libpythonfmu-export.so"))
    glibc = ".".join(map(str, floors.pop("GLIBC")))
    others = ", ".join(f"{interface}_{'.'.join(map(str, version))}" for interface, version in sorted(floors.items()))
    return f"glibc {glibc} or newer and a libstdc++ and libgcc_s with {others}"


def _pythonfmu_windows_imports() -> str:
    """The DLLs pythonfmu's Windows binary imports but the Universal C Runtime's and kernel32."""
    imports = binary_floor.pe_imports(_pythonfmu_binary("win64", "pythonfmu-export.dll"))
    return ", ".join(f"<code>{dll}</code>" for dll in imports
                     if dll != "kernel32.dll" and not dll.startswith("api-ms-win-crt-"))


def index_html(model_description, model):
    """The page, from the FMU's modelDescription.xml (bytes) and its resources/model.json (dict)."""
    dt, duration = model["reference_dt"], model["reference_duration"]
    facts = ArmFacts(model["arm"], model["arm_title"], model["n_joints"])
    tested, untested = TESTED, UNTESTED
    body = f"""{heading("ilc_controller", facts)} written in Python (numpy) and packed with pythonfmu: it
needs a Python installation on the machine that runs it (see <a href="#host">What the host needs</a>).</p>

{contents()}

<h2 id="use">Use</h2>
{reference_start(model_description, facts)}

<h3 id="host">What the host needs</h3>
<ul>
<li>CPython 3 (built and tested with 3.11) with numpy &ge; 1.24, scipy &ge; 1.10 and casadi &ge;
{html.escape(model["casadi_version"])} (the version the nominal model was serialized with);
<code>resources/requirements.txt</code> lists them. The FMU carries its own Python code (the law, the
reference and memory readers, pythonfmu's Python part); a package it cannot import makes
instantiation fail with a message naming the module and the Python that searched for it.</li>
<li>The model description says <code>needsExecutionTool="true"</code>: the FMU runs only where that
Python is installed. Some importers refuse such FMUs, PyFMI for one (reported, {untested.lower()} here).</li>
<li>Python hosts (fmpy, libcosimpy) run the FMU in their own interpreter: {tested}.</li>
<li>Linux hosts that are not Python (fmusim, the FMU Compliance Checker, Simulink, Modelica tools): the
binary does not link libpython; start the host with, from the Python that has the packages (built
as a shared library),
{pre(C_HOST_RECIPE)}
{tested} in fmusim (ten full trials, exit status 0 each).</li>
<li>Linux: <code>binaries/linux64</code> is pythonfmu's own build, which this project does not compile: it
needs {_pythonfmu_linux_needs()} (GCC 12's libstdc++; read from its symbol versions), whatever the Python
does.</li>
<li>Windows: <code>binaries/win64</code> is pythonfmu's, with Python on <code>PATH</code>; it imports
{_pythonfmu_windows_imports()} (the Visual C++ 2019 or later redistributable) besides the Universal C Runtime:
{untested.lower()}.
macOS: no binary.</li>
</ul>

<h3 id="trials">Running N trials</h4>
<h4>fmpy &mdash; {tested}</h4>
<p>This script (<code>documentation/run_trials.py</code> in the FMU; a test of this project runs that
very file) closes the loop on the arm FMU <code>{facts.plant}.fmu</code> of the same project and prints the
error of each trial: <code>python run_trials.py ilc_controller.fmu {facts.plant}.fmu 4 0.001</code>.</p>
{pre(RUN_TRIALS.read_text())}
<h4>Simulink &mdash; {untested} (no MATLAB here)</h4>
<p>With the FMU Import block; each <code>sim</code> is one trial. Block parameter names and port numbers
can differ between releases: check them in the block dialog. pythonfmu FMUs are reported to fail to
load when Python is not on <code>PATH</code> (pythonfmu issue #110).</p>
{pre(simulink_script("ilc_controller.fmu", True, facts))}
{modelica_recipe("ilc_controller", facts)}

{LAW_SECTION}

<h2 id="time">Time, steps and the reference</h2>
<ul>
{reference_and_sampling(dt, duration, facts.n)}
<li><b>Any fixed communication step h.</b> The first <code>fmi2DoStep</code> (at t = 0) fixes h for
the trial. On another h than the reference's period the reference is resampled onto t_n = n h from a
quintic Hermite spline through its q_d, qd_d and qdd_d, so that the resampled qd_d and qdd_d are the
exact derivatives of the resampled q_d, and tau_id is computed on that grid (about a second for
20 000 samples, at the first step, once per process and step). A Simulink model at 1 ms and a master
at the reference's own period both work; the learning memory is on the trial's grid.</li>
<li>A step of another size than the first (beyond 1e-5 relative), a point off the grid n h or beyond
the reference is refused: the FMU logs the reason as an error, for example <code>communication step
0.002 s differs from this trial's fixed step 0.001 s</code>, and returns <code>fmi2Discard</code>
(nothing computed, the instance still usable). It would rather say <code>fmi2Error</code>, but
pythonfmu 0.7.0 reports every Python exception as <code>fmi2Fatal</code>, and only
<code>fmi2Discard</code> leaves a refused step recoverable.</li>
<li>The FMU does not handle variable communication steps
(<code>canHandleVariableCommunicationStepSize="false"</code>) and does not save states.</li>
</ul>

{trial_loop("Parameters are read when initialization mode ends.",
            "(a wrong parameter or file ends the call, with fmi2Fatal as pythonfmu reports any Python error, and "
            "a one-line message naming it)",
            "the call returns <code>fmi2OK</code> (pythonfmu 0.7.0 returns it from <code>fmi2Terminate</code> "
            "whatever its Python side reports; the message's status is <code>fmi2Warning</code>)", facts.n)}

<h2 id="variables">Variables</h2>
{variables_table(model_description)}"""
    return (
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"/><title>ilc_controller</title>\n"
        f"<style>\n{STYLE}\n</style></head><body>\n{body}\n</body></html>\n"
    ).encode()
