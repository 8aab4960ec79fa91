"""documentation/index.html of ilc_controller_native.fmu: what the controller does and how to run its trials,
for a user who may never see this repository. The law, the variable table, the fmpy example and the
Simulink and Modelica sketches are those of the Python-backed FMU's page (`documentation`), for this FMU."""

from html import escape

from .. import toolchain
from .documentation import (
    LAW_SECTION,
    RUN_TRIALS,
    STYLE,
    TESTED,
    UNTESTED,
    contents,
    heading,
    modelica_recipe,
    pre,
    reference_and_sampling,
    reference_start,
    simulink_script,
    trial_loop,
    variables_table,
)
from .native_sources import MODEL_IDENTIFIER

FMU_NAME = f"{MODEL_IDENTIFIER}.fmu"
PLATFORMS = {  # binaries/<platform> -> what it is, its toolchain target, how it was tested
    "linux64": ("Linux x86-64", "linux-x86_64", f"{TESTED} in fmpy, fmusim and a C host on Debian 12 (glibc 2.36); "
                "the glibc symbol versions it needs inspected, not run on an older glibc"),
    "win64": ("Windows x86-64", "windows-x86_64", f"{TESTED} under Wine with a C host, against the Linux binary; "
              "not run on a real Windows"),
    "darwin64": ("macOS, one universal binary for x86-64 and arm64", "macos-x86_64",
                 f"{UNTESTED} (nothing here runs it; its format, exports and the minimum macOS of both slices "
                 "inspected)"),
}


def index_html(model_description, dt, duration, platforms, facts):
    """The page, from the FMU's modelDescription.xml (bytes), its reference's period and length, the
    platforms it has binaries for and its arm (documentation.ArmFacts)."""
    tested, untested = TESTED, UNTESTED
    binaries = "".join(f"<li><code>binaries/{p}</code>: {PLATFORMS[p][0]}, runs on "
                       f"{escape(toolchain.minimum_os(PLATFORMS[p][1]))} &mdash; {PLATFORMS[p][2]}</li>"
                       for p in platforms)
    body = f"""{heading(MODEL_IDENTIFIER, facts)} compiled from C: the host needs nothing but this FMU. It has the
variables, the behaviour and the messages of the Python-backed <code>ilc_controller.fmu</code> of the same
project, whose outputs and learning memories it reproduces to rounding.</p>

{contents()}

<h2 id="use">Use</h2>
{reference_start(model_description, facts)}

<h3 id="host">What the host needs</h3>
<p>Nothing but the FMU: no Python, no other library (<code>needsExecutionTool="false"</code>). It holds</p>
<ul>{binaries}</ul>
<p>and its C sources (<code>sources/</code>, C99, listed in the model description) for any other platform:
compile the files of <code>SourceFiles</code> with <code>-I sources</code> into a shared library named
<code>{MODEL_IDENTIFIER}</code>. Paths (<code>reference</code>, <code>memory_in</code>,
<code>memory_out</code>) are absolute or relative to the host's working directory; only regular files
are read, and memories are replaced atomically.</p>

<h3 id="trials">Running N trials</h4>
<h4>fmpy &mdash; {tested}</h4>
<p>This script (<code>documentation/run_trials.py</code> in the FMU, the one the Python-backed FMU ships)
closes the loop on the arm FMU <code>{facts.plant}.fmu</code> of the same project and prints the error of each
trial: <code>python run_trials.py {FMU_NAME} {facts.plant}.fmu 4 0.001</code>.</p>
{pre(RUN_TRIALS.read_text())}
<p>Reference-FMUs <code>fmusim</code> runs a trial from an input file of q and qd: {tested}.</p>
<h4>Simulink &mdash; {untested} (no MATLAB here)</h4>
<p>With the FMU Import block; each <code>sim</code> is one trial. Block parameter names and port numbers
can differ between releases: check them in the block dialog.</p>
{pre(simulink_script(FMU_NAME, False, facts))}
{modelica_recipe(MODEL_IDENTIFIER, facts)}

{LAW_SECTION}

<h2 id="time">Time, steps and the reference</h2>
<ul>
{reference_and_sampling(dt, duration, facts.n)}
<li><b>Any fixed communication step h.</b> The first <code>fmi2DoStep</code> (at t = 0) fixes h for
the trial. On another h than the reference's period the reference is resampled onto t_n = n h from a
quintic Hermite spline through its q_d, qd_d and qdd_d, so that the resampled qd_d and qdd_d are the
exact derivatives of the resampled q_d, and tau_id is computed on that grid. The learning memory is on
the trial's grid.</li>
<li>A step of another size than the first (beyond 1e-5 relative), a point off the grid n h or beyond
the reference is refused with <code>fmi2Error</code> and the reason logged, for example
<code>communication step 0.002 s differs from this trial's fixed step 0.001 s, set by its first step:
the controller needs one fixed communication step per trial</code>; <code>fmi2Reset</code> starts
again.</li>
<li>The FMU does not handle variable communication steps
(<code>canHandleVariableCommunicationStepSize="false"</code>) and does not save states
(<code>canGetAndSetFMUstate="false"</code>: <code>fmi2GetFMUstate</code> returns <code>fmi2Error</code>).</li>
</ul>

{trial_loop("Parameters are read when initialization mode ends and cannot be set after it.",
            "(a wrong parameter or file ends the call with <code>fmi2Error</code> and a one-line message naming it)",
            "the call returns <code>fmi2Warning</code>", facts.n)}

<h2 id="variables">Variables</h2>
{variables_table(model_description)}"""
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"/><title>{MODEL_IDENTIFIER}</title>\n"
        f"<style>\n{STYLE}\n</style></head><body>\n{body}\n</body></html>\n"
    ).encode()
