"""documentation/index.html of the plant FMU (both editions): equations, disturbance model, platforms and how
each was tested, how to use it in fmpy, fmusim, Modelica tools and Simulink, the sources, the variables."""

from html import escape

import numpy as np

from .. import toolchain
from ..html_contents import contents_list
from .variables import (
    DEFAULT_N_SUBSTEPS,
    PLATFORM_SINES,
    STEP_SIZE,
    STOP_TIME,
    TYPES,
    array_variables,
    home_posture,
    model_variables,
    vr_table,
)

# binaries/<folder> -> (toolchain targets, how it is tested)
_WINE = ("tested: run under Wine 8 (Debian's wine64) by a small cross-compiled Windows host program: a 2 s "
         "co-simulation under a torque profile gives q equal to the Linux binary's within 1e-12 rad; inspected: "
         "it imports only kernel32 and the Universal C Runtime; not run on a real Windows")
_LINUX = ("tested by the project's test suite on Debian 12 (glibc 2.36): fmpy (CS and ME), the Reference-FMUs "
          "fmusim (CS and ME), {checker}a rebuild from sources/ with fmpy; inspected: the glibc symbol versions it "
          "needs; not run on an older glibc")
_MAC = ("untested: nothing here runs macOS; inspected: the test suite checks that the binary is a Mach-O dynamic "
        "library of its architecture(s), with the minimum macOS of every slice, that exports exactly the FMI "
        "functions and links only libSystem")
PLATFORMS = {
    "2.0": {
        "linux64": (("linux-x86_64",), _LINUX.format(checker="the FMU Compliance Checker (CS and ME), libcosim, ")
                    + ", two prefixed copies of the sources linked into one program"),
        "win64": (("windows-x86_64",), _WINE),
        "darwin64": (("macos-x86_64", "macos-aarch64"), _MAC),
    },
    "3.0": {
        "x86_64-linux": (("linux-x86_64",), _LINUX.format(checker="")),
        "x86_64-windows": (("windows-x86_64",), _WINE),
        "x86_64-darwin": (("macos-x86_64",), _MAC),
        "aarch64-darwin": (("macos-aarch64",), _MAC),
    },
}

_STYLE = """
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; line-height: 1.45; }
table { border-collapse: collapse; font-size: 90%; }
td, th { border: 1px solid #bbb; padding: 0.15em 0.5em; text-align: left; vertical-align: top; }
code, pre { background: #f4f4f4; }
pre { padding: 0.6em; overflow-x: auto; }
"""


def _unit(v) -> str:
    if v.unit:
        return v.unit
    return TYPES[v.declared_type][1] if v.declared_type else ""


def _start(value) -> str:
    if value is None:
        return ""
    return str(value).lower() if isinstance(value, bool) else f"{value:.6g}"


def _variable_rows(arm, fmi_version: str) -> str:
    rows = []
    if fmi_version == "2.0":
        for v in model_variables(arm):
            rows.append(
                f"<tr><td><code>{escape(v.name)}</code></td><td>{v.vr}</td><td>{v.type}</td><td>{v.causality}</td>"
                f"<td>{v.variability}</td><td>{escape(_unit(v))}</td><td>{_start(v.start)}</td>"
                f"<td>{escape(v.description)}</td></tr>")
        return "\n".join(rows)
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    rows.append("<tr><td><code>time</code></td><td>0</td><td>Float64</td><td>independent</td><td>continuous</td>"
                "<td>s</td><td></td><td>Simulation time</td></tr>")
    for a in array_variables(arm):
        v = a.first
        kind = types[v.type] + (f"[{a.count}]" if a.count > 1 else "")
        description = v.description.rsplit(", joint", 1)[0].rsplit(", link", 1)[0]
        start = _start(v.start) + (", &hellip;" if a.count > 1 and v.start is not None else "")
        rows.append(
            f"<tr><td><code>{escape(a.name)}</code></td><td>{v.vr}</td><td>{kind}</td><td>{v.causality}</td>"
            f"<td>{v.variability}</td><td>{escape(_unit(v))}</td><td>{start}</td><td>{escape(description)}</td></tr>")
    return "\n".join(rows)


def _platform_rows(fmi_version: str, platforms) -> str:
    rows = []
    for folder, (targets, tested) in PLATFORMS[fmi_version].items():
        if folder not in platforms:
            rows.append(f"<tr><td><code>{folder}</code></td><td colspan=\"3\">not in this FMU: it was built without "
                        "zig (<code>pip install ziglang</code> and rebuild, or build it from <code>sources/</code>)"
                        "</td></tr>")
            continue
        how = []
        for target in targets:
            spec = toolchain.TARGETS[target]
            compiler = ("the machine's C compiler" if toolchain.uses_host_compiler(target)
                        else f"<code>zig cc -target {spec.zig}</code>")
            how.append(f"{target}: {compiler} ({escape(toolchain.compiler_identity(target))})")
        built = "; ".join(how) + (", joined into one universal binary" if len(targets) > 1 else "")
        minimum = escape(toolchain.minimum_os(targets[0]))
        rows.append(f"<tr><td><code>{folder}</code></td><td>{minimum}</td><td>{built}</td><td>{tested}</td></tr>")
    return "\n".join(rows)


def _use(arm, fmi_version: str, fmu: str, fmu2: str) -> str:
    """How to use the FMU in each host, marked tested (by this project's test suite) or untested."""
    tested, untested = "<b>[tested]</b>", "<b>[untested]</b>"
    if fmi_version == "2.0":
        fmpy = f"""<pre>
from fmpy import simulate_fmu
result = simulate_fmu("{fmu}", stop_time=1.0, output_interval=1e-3,
                      start_values={{"tau[{min(2, arm.n)}]": 10.0, "platform_accel_rms": 0.2, "trial": 3}})
print(result["q[{min(2, arm.n)}]"][-1])
</pre>"""
        n = arm.n
        tau = f"tau[1]..tau[{n}]"
        checker = f"""<h3>FMU Compliance Checker {tested}</h3>
<p><code>fmuCheck.linux64 -h 0.001 -i tau.csv -o out.csv {fmu}</code> with <code>tau.csv</code> holding the columns
<code>time,tau[1],...,tau[{n}]</code>; its Model Exchange run uses explicit Euler at the step <code>-h</code>. The
Compliance Checker reads FMI 1.0 and 2.0 only.</p>
<h3>libcosim {tested}</h3>
<p>The scenario archives of ilc-fmi (SSP 1.0) run in libcosim with this FMU; libcosim reads FMI 2.0 only.</p>"""
        simulink_mode = "Co-Simulation or Model Exchange"
    else:
        fmpy = f"""<pre>
from fmpy import simulate_fmu
result = simulate_fmu("{fmu}", stop_time=1.0, output_interval=1e-3,
                      start_values={{"tau": {[0] + [10] + [0] * (arm.n - 2) if arm.n > 1 else [10]},
                                    "platform_accel_rms": 0.2, "trial": 3}})
print(result["q"][-1])  # the {arm.n} joint angles at the end
</pre>"""
        tau = f"tau ({arm.n} values separated by blanks in one column)"
        checker = f"""<h3>FMU Compliance Checker</h3>
<p>It reads FMI 1.0 and 2.0 only: use <code>{fmu2}</code>, the FMI 2.0 edition of this model.</p>
<h3>libcosim</h3>
<p>libcosim reads FMI 2.0 only: use <code>{fmu2}</code>.</p>"""
        simulink_mode = "Co-Simulation or Model Exchange"
    return f"""<h3>fmpy {tested}</h3>
{fmpy}
<p>Both interfaces: <code>fmi_type="ModelExchange"</code> integrates with fmpy's own solver (CVode).</p>
<h3>fmusim (Reference-FMUs) {tested}</h3>
<p><code>fmusim --interface-type cs --output-interval 0.001 --stop-time 1 --input-file tau.csv
--output-file out.csv {fmu}</code> with <code>tau.csv</code> holding the columns <code>time</code> and
{tau}; <code>--interface-type me --solver cvode</code> for Model Exchange.</p>
{checker}
<h3>Dymola {untested}</h3>
<p><i>File &gt; Import &gt; FMU</i>, choose <code>{fmu}</code> and the interface (Model Exchange lets Dymola
integrate the arm with its own solver; Co-Simulation steps the RK4 inside the FMU). Dymola creates a block with
the input <code>tau</code> and the outputs <code>q</code>, <code>qd</code>; connect a torque source and set the
parameters in the block's dialog. On Windows the block loads <code>binaries/{"win64" if fmi_version == "2.0"
else "x86_64-windows"}</code>.</p>
<h3>OpenModelica {untested}</h3>
<p>OMEdit: <i>File &gt; Import &gt; FMU</i>, or <code>importFMU("{fmu}")</code> in a script, then instantiate the
generated block as in Dymola.</p>
<h3>Simulink {untested}</h3>
<p>Add the <i>FMU</i> block (library <i>Simulink Extras / FMU Import</i>) and select <code>{fmu}</code>; the block
asks for the mode ({simulink_mode}: fixed-step RK4 inside the FMU at the block's sample time, or Simulink's
solver integrating the states). Parameters appear on the block's parameter tab; the input port takes the {arm.n}
torques, the output ports give q and qd. Simulink does not compile <code>sources/</code>: it needs the binary of
its platform (see the table above).</p>"""


# The page's sections in order, "Use" first (id, title, level): the contents list links them.
SECTIONS = (("use", "Use", 2), ("start", "Starting on the reference", 3), ("platforms", "Platforms", 2),
            ("model", "Model", 2), ("disturbance", "Disturbance: a robot on a wheeled mobile platform", 2),
            ("measurement", "Measurement and communication", 2), ("cosimulation", "Co-Simulation", 2),
            ("sources", "Sources", 2), ("variables", "Variables", 2))


def _inertial_frame(arm) -> str:
    if arm.convention == "standard-dh":
        return ("standard DH: frame <i>i</i> at the far end of link <i>i</i>, after its d, a and alpha; the model "
                "moves them into the joint's frame itself")
    if arm.convention == "modified-dh":
        return "modified DH: Craig's frame <i>i</i> of joint <i>i</i>"
    return "URDF: the child link's frame of joint <i>i</i>"


def _kinematics(arm) -> str:
    """The model's kinematics in words, for the arm's convention."""
    n, tool = arm.n, arm.tool
    if arm.convention == "modified-dh":
        frames = ("the modified Denavit&ndash;Hartenberg table of the arm (Craig): frame <i>i</i> is reached from "
                  "frame <i>i</i>&minus;1 by RotX(&alpha;<sub>i</sub>) TransX(a<sub>i</sub>) RotZ(q<sub>i</sub>) "
                  "TransZ(d<sub>i</sub>)")
    elif arm.convention == "standard-dh":
        frames = ("the standard Denavit&ndash;Hartenberg table of the arm: frame <i>i</i> is reached from frame "
                  "<i>i</i>&minus;1 by RotZ(q<sub>i</sub>) TransZ(d<sub>i</sub>) TransX(a<sub>i</sub>) "
                  "RotX(&alpha;<sub>i</sub>)")
    else:
        frames = ("the joints of the arm's URDF: frame <i>i</i> is reached from frame <i>i</i>&minus;1 by the joint's "
                  "origin (xyz, rpy) and a rotation by q<sub>i</sub> about its axis")
    return (f"Kinematics follow {frames}; the tool point lies at ({tool[0]:g}, {tool[1]:g}, {tool[2]:g}) m in "
            f"frame {n}.")


def documentation_html(arm, fmi_version: str = "2.0", platforms=("linux64",)) -> str:
    """The page of the arm's plant for the FMI 2.0 or 3.0 edition whose binaries are `platforms` (folders)."""
    v = "fmi2" if fmi_version == "2.0" else "fmi3"
    n, name = arm.n, arm.name
    fmu2 = f"{name}.fmu"
    fmu = fmu2 if fmi_version == "2.0" else f"{name}_fmi3.fmu"
    interface = (f"inputs <code>tau[1]</code>..<code>tau[{n}]</code>, outputs <code>q[i]</code>, <code>qd[i]</code>"
                 if fmi_version == "2.0" else
                 f"Float64 arrays of {n}: input <code>tau</code>, outputs <code>q</code>, <code>qd</code>")
    vr = vr_table(n)
    steps_per_trial = round(9.8 / STEP_SIZE)
    home_degrees = ", ".join(f"{np.degrees(q):.4g}" for q in arm.home).replace("-", "&minus;")
    darwin_note = ("FMI 2.0 has one macOS folder, <code>darwin64</code>; it holds a universal binary (x86_64 and "
                   "arm64) so that Intel and Apple-silicon Macs both load it natively." if fmi_version == "2.0" else
                   "FMI 3.0 has a folder per architecture: <code>x86_64-darwin</code> and "
                   "<code>aarch64-darwin</code>.")
    build_hint = ("e.g. <code>fmpy.build.build_platform_binary(unzipped_dir)</code>, which reads the source file "
                  "list from modelDescription.xml" if fmi_version == "2.0" else
                  "the file list is in <code>sources/buildDescription.xml</code>; "
                  "<code>fmpy.build.build_platform_binary(unzipped_dir)</code> reads it")
    headers = ", ".join(f"<code>{name}</code>" for name in (
        ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h") if fmi_version == "2.0" else
        ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")))
    variables_note = (
        f"Value references come in blocks of {vr['qd']}: element <i>i</i> of a joint vector is at block + <i>i</i> "
        f"(<code>q[i]</code> = i, <code>qd[i]</code> = {vr['qd']} + i, <code>tau[i]</code> = {vr['tau']} + i, "
        f"&hellip;); the physical parameters follow in the order of the parameter vector from {vr['p']}."
        if fmi_version == "2.0" else
        "Each vector is one array variable whose value reference is that of its first element in the FMI 2.0 "
        f"edition (<code>q</code> = 1, <code>qd</code> = {vr['qd'] + 1}, <code>tau</code> = {vr['tau'] + 1}, the "
        f"link parameters <code>mass</code>, <code>com_x</code>, &hellip; from {vr['p']} in blocks of {n}); value "
        "reference 0 is the time. The FMI 2.0 edition's <code>mass[1]</code> is element 1 of <code>mass</code> here.")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{name} plant FMU</title>
<style>{_STYLE}</style>
</head>
<body>
<h1>{name} &mdash; {escape(arm.title)} plant FMU (FMI {fmi_version})</h1>

<p>An FMI {fmi_version} FMU for Model Exchange and Co-Simulation of the rigid-body dynamics of the {n}-joint
{escape(arm.title)}, made from the arm file <code>resources/arm.toml</code> (<code>{name}</code>). Input: joint
torques. Outputs and continuous states: joint angles q and velocities qd ({interface}). With its parameters left
at their start values it is the arm file's arm: the inertial set <code>{escape(arm.default_set)}</code>, the file's
armature and viscous and Coulomb friction per joint, no payload, gravity {arm.gravity:g} m/s&sup2; along &minus;z
of the base, no disturbance, no torque limit. The FMU holds no scenario's values: a scenario sets its own as
parameters when it instantiates the FMU.</p>

{contents_list(SECTIONS)}

<h2 id="use">Use</h2>
<h3 id="start">Starting on the reference</h3>
<p>The initial state is (<code>q0</code>, <code>qd0</code>), by default {home_posture(arm)} at rest. To start a
trial on a reference, set them to its first sample q_d(0), qd_d(0): the controller FMU
<code>ilc_controller.fmu</code> of the same project lists its reference's under "Starting on the reference",
and <code>ilc-fmi show SCENARIO</code> prints a scenario's, with the settled start (where the arm rests under
the controller before the trial) when the scenario starts settled.</p>
{_use(arm, fmi_version, fmu, fmu2)}

<h2 id="platforms">Platforms</h2>
<table>
<tr><th>binaries/</th><th>runs on</th><th>built with</th><th>tested</th></tr>
{_platform_rows(fmi_version, platforms)}
</table>
<p>Every binary needs nothing but the operating system's C runtime (glibc and libm on Linux, the Universal C
Runtime on Windows, libSystem on macOS). {darwin_note}</p>

<h2 id="model">Model</h2>
<p>{_kinematics(arm)} The
inertial parameters of link <i>i</i> (mass, centre of mass and inertia about the centre of mass) are FMU
parameters, in the arm file's own frame of link <i>i</i> and with its numbers ({_inertial_frame(arm)}), as are
armature, friction, payload and the gravity vector.</p>
<pre>
M(q) qdd + C(q, qd) qd + G(q, g_eff) + tau_f(qd) = tau_a

  M         joint-space inertia of the links and the payload, plus diag(armature)
  C qd      Coriolis and centrifugal torques
  G         gravity torques for the effective gravity g_eff (below)
  tau_f     damping[i] qd[i] + coulomb[i] tanh(qd[i] / coulomb_velocity)
  tau_a     applied torque: tau, or clamp(tau, -tau_max, tau_max) when tau_saturation = true
  payload   point mass payload_mass at the tool point + (payload_x, payload_y, payload_z) in frame {n}

der(q)  = qd
der(qd) = M(q)^-1 (tau_a - C(q, qd) qd - G(q, g_eff) - tau_f(qd))
</pre>
<p>The right-hand side is C code generated by CasADi from a recursive Newton&ndash;Euler model (the mass matrix
from its exact Jacobian, solved by an LDL<sup>T</sup> factorisation), with all parameters symbolic, so a change
of any parameter needs no new code.</p>

<h2 id="disturbance">Disturbance: a robot on a wheeled mobile platform</h2>
<p>The base of the arm stands on a platform on wheels. It is not quite level and it moves. Both effects reach
the arm only through the gravity vector seen in the base frame, which replaces
(<code>gravity_x</code>, <code>gravity_y</code>, <code>gravity_z</code>) = g in the dynamics:</p>
<pre>
g_eff(t) = R_tilt g - a_base(t)

a_base,j(t) = A_j sum_(k=1..{PLATFORM_SINES}) sin(2 pi f_jk t + phi_jk),   j = x, y, z
A_x = A_y = platform_accel_rms sqrt(2/{PLATFORM_SINES}),   A_z = platform_accel_rms_z sqrt(2/{PLATFORM_SINES})
f_jk ~ U[platform_f_min, platform_f_max] Hz,   phi_jk ~ U[0, 2 pi)

R_tilt = R(u, theta)^T,   u = (-sin psi, cos psi, 0),   theta ~ U[0, platform_tilt_max],   psi ~ U[0, 2 pi)
</pre>
<p>a_base is the platform acceleration in base coordinates (horizontal x, y; vertical z optional); each axis has
RMS <code>platform_accel_rms</code> (x and y) or <code>platform_accel_rms_z</code>. R(u, &theta;) tilts the base
z axis by &theta; towards azimuth &psi;. All random numbers come from splitmix64 seeded with
(<code>seed</code> &lt;&lt; 32) | <code>trial</code>, drawn in the order &theta;, &psi;, then for each axis x, y, z
the pairs (f, &phi;) of its {PLATFORM_SINES} sinusoids. A given (seed, trial) reproduces the same motion bit for
bit; another trial index gives another, independent motion: the non-repetitive disturbance that iterative learning
cannot learn. The disturbance is off by default (RMS 0, tilt 0).
The local variables <code>a_base[j]</code> and <code>g_eff[j]</code> show it at the current time.</p>
<p>The platform may also rock on its tyres (<code>platform_rock_rms</code>, rad RMS per horizontal axis, between
<code>platform_rock_f_min</code> and <code>platform_rock_f_max</code>, about axes
<code>platform_pivot_height</code> below the base): the rocking angles rotate gravity into the base frame, the
base accelerates by alpha &times; r and turns with the angular acceleration alpha, which the dynamics take as
the parameters <code>base_alpha_x</code>, <code>base_alpha_y</code> (added to the rocking's). The rocking's
angular velocity, whose terms are of second order in a small rocking, is neglected. Its sinusoids lie on an
even frequency grid with phases drawn per trial (a second random stream, which leaves the draws above as they
were). <code>friction_variation</code> scales each joint's damping and Coulomb friction per trial by
1 + variation N(0, 1).</p>

<h2 id="measurement">Measurement and communication</h2>
<p>What the plant reports can be what a controller of the real arm sees: <code>encoder_resolution</code>
(Co-Simulation) rounds the reported <code>q</code> to the encoder's grid; <code>velocity_from_position</code>
(Co-Simulation) reports <code>qd</code> as the backward difference of the reported <code>q</code> over the last
step. Both are effects of a sensor sampled at the communication points, so they belong to Co-Simulation only:
in Model Exchange <code>q</code> and <code>qd</code> are the continuous states the host integrates, never a
rounded reading of them (an integrator that reads back another value than the state it set goes wrong), and
the host samples and quantises them itself where it wants a measurement;
<code>q_offset[i]</code> is a joint-zero offset (the arm moves as if at q + q_offset while the joint reports
q). In Co-Simulation, <code>input_delay</code> delays the torque command by whole communication steps and
<code>input_jitter</code> by up to that many more, drawn per step from (seed, trial, step); a command never
replaces a newer one. All are off by default.</p>

<h2 id="cosimulation">Co-Simulation</h2>
<p>Each <code>{v}DoStep</code> from t to t + h takes <code>n_substeps</code> (default {DEFAULT_N_SUBSTEPS})
classical Runge&ndash;Kutta steps of equal size, with the torque held at its value at t and the disturbance
evaluated at the stage times. The step ends exactly on t + h; variable communication step sizes are accepted.
With a 1 ms step the sub-steps are about 0.25 ms; against a tight-tolerance reference a 0.4 s torque step
from rest then stays within 1e-9 rad and 1e-8 rad/s, and the error falls with the fourth power of the sub-step.
FMU states (get, set, serialize) hold the whole model data, time and parameters included; a state handed back
is checked value by value (bounds, finiteness, the physical checks below) before it is used.</p>
<p>The default experiment is {STOP_TIME} s in steps of 9.8/{steps_per_trial} s (the sample period of the
paper's 9.8 s trajectory). With no torque the arm falls from its home posture and its light wrist joints spin
fast: a host that runs the default experiment naively, such as the FMU Compliance Checker (explicit Euler at
stop time / 500 in Model Exchange, zero input), stays finite over 1 s (2 ms steps), where over 9.8 s (20 ms
steps) it diverged after 1.4 s.</p>
<p>Model Exchange has no events. The initial state is (<code>q0</code>, <code>qd0</code>), by default
{home_posture(arm)}, ({home_degrees})&deg;, at rest. Parameters are fixed: set them before
<code>{v}ExitInitializationMode</code>. Values outside [min, max], NaN or infinite inputs and states are rejected
with <code>{v}Error</code> and a message naming the variable. At the end of initialization every link must have a
positive mass and an inertia tensor that a rigid body can have (positive definite, principal moments within the
triangle inequality up to 1e-9 of their sum, the arm file reader's tolerance: every arm file it accepts
initialises), or mass 0 and a positive semi-definite inertia tensor (a frame, or a lumped inertia);
otherwise <code>{v}ExitInitializationMode</code> returns <code>{v}Error</code> naming the
link and its parameters. A state or acceleration that becomes non-finite (the arm driven far beyond its limits)
returns <code>{v}Discard</code>: the step is not taken, the values stay those of the last successful time, and
<code>{v}Terminate</code> may follow, as the standard allows after a discard (after <code>{v}Error</code> only
<code>{v}Reset</code> or <code>{v}FreeInstance</code>).</p>

<h2 id="sources">Sources</h2>
<p><code>sources/</code> builds the binary on any platform with a C99 or C++ compiler ({build_hint}). It holds</p>
<ul>
<li><code>{v}Functions.c</code> &mdash; the FMI {fmi_version} API, mapped onto</li>
<li><code>instance.c</code>, <code>instance.h</code> &mdash; an instance whatever the FMI version: the calling
sequence, argument checks, logging, FMU states;</li>
<li><code>model.h</code>, <code>internal_names.h</code>, <code>config.h</code> &mdash; the interface between that
API and the model, and the model's data;</li>
<li><code>model.c</code> &mdash; get/set by value reference, derivatives, the RK4 co-simulation step, the checks;</li>
<li><code>platform.c</code>, <code>platform.h</code> &mdash; the mobile-platform disturbance and its random
number generator;</li>
<li><code>variables.c</code>, <code>variables.h</code> &mdash; value references, names, start values and bounds,
generated from the same table as <code>modelDescription.xml</code>;</li>
<li><code>{name}_dynamics.c</code>, <code>{name}_dynamics.h</code> &mdash; the forward dynamics generated by
CasADi, and <code>forward_dynamics.h</code>, which names it for <code>model.c</code>;</li>
<li>{headers} &mdash; the standard's FMI {fmi_version} headers, unmodified.</li>
</ul>
<p>Built as a shared library only the FMI functions are exported. To link the sources statically next to other
FMUs, define <code>{v.upper()}_FUNCTION_PREFIX</code> (e.g. <code>-D{v.upper()}_FUNCTION_PREFIX={name}_</code>):
the FMI functions and every internal function and table then carry the prefix, so two copies with different
prefixes link into one program. The sources compile warning-free with <code>-Wall -Wextra -Werror</code> as C99
and as C++. The shipped binaries were built with <code>{' '.join(toolchain.CFLAGS)}</code>.</p>

<h2 id="variables">Variables</h2>
<p>{variables_note}</p>
<table>
<tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>unit</th><th>start</th>
<th>description</th></tr>
{_variable_rows(arm, fmi_version)}
</table>
</body>
</html>
"""
