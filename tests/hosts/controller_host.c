/* A minimal FMI 2.0 Co-Simulation host for the learning controller, for Linux (dlopen) and Windows
 * (LoadLibrary): one trial from a file of measurements.
 *
 *     controller_host LIBRARY GUID RESOURCE_URI STEP INPUTS TRIAL MEMORY_IN MEMORY_OUT OUTPUT.csv [late]
 *
 * INPUTS has one line per sample, q[1..7] then qd[1..7] separated by blanks: line n is the measurement at
 * t = n STEP. The host sets trial, memory_in ("-" for none) and memory_out, sets the inputs of sample 0,
 * leaves initialization, then makes one step per further line (setting that line's inputs after the
 * step), and terminates. With `late` it sets no input during initialization, as some hosts do: the
 * inputs of sample 0 follow the first read of the outputs, before the first step. It writes tau[1..7] and e[1..7] of every sample to OUTPUT.csv with 17
 * significant digits. Exit status 0 when every FMI call returned OK, else 1 with the FMU's messages on
 * stderr. Value references are the controller's: q 0, qd 7, tau 14, e 42, memory_in 82, memory_out 83,
 * trial 84.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define open_library(path) LoadLibraryA(path)
#define symbol(library, name) ((void *)GetProcAddress(library, name))
#else
#include <dlfcn.h>
typedef void *Library;
#define open_library(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define symbol(library, name) dlsym(library, name)
#endif

#define MAX_SAMPLES 100000

static void logger(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)environment;
    (void)status;
    fprintf(stderr, "%s [%s]: %s\n", name, category, message);
}

static int check(fmi2Status status, const char *call) {
    if (status == fmi2OK) return 0;
    fprintf(stderr, "%s returned %d\n", call, (int)status);
    return 1;
}

int main(int argc, char **argv) {
    static double inputs[MAX_SAMPLES][14];
    const fmi2ValueReference input_vr[14] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
    fmi2ValueReference output_vr[14];
    const fmi2ValueReference trial_vr = 84, memory_vr[2] = {82, 83};
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetStringTYPE *set_string;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2Component c;
    fmi2String memories[2];
    fmi2Integer trial;
    double step, outputs[14];
    size_t n = 0, k;
    int i, failed = 0;
    Library library;
    FILE *in, *out;
    int late;
    if (argc != 10 && !(argc == 11 && strcmp(argv[10], "late") == 0)) {
        fprintf(stderr, "usage: %s LIBRARY GUID RESOURCE_URI STEP INPUTS TRIAL MEMORY_IN MEMORY_OUT OUTPUT.csv "
                "[late]\n", argv[0]);
        return 2;
    }
    late = argc == 11;
    step = atof(argv[4]);
    trial = atoi(argv[6]);
    memories[0] = strcmp(argv[7], "-") == 0 ? "" : argv[7];
    memories[1] = argv[8];
    for (i = 0; i < 7; i++) {
        output_vr[i] = (fmi2ValueReference)(14 + i);
        output_vr[7 + i] = (fmi2ValueReference)(42 + i);
    }
    in = fopen(argv[5], "r");
    if (!in) return 2;
    while (n < MAX_SAMPLES) {
        for (i = 0; i < 14 && fscanf(in, "%lf", &inputs[n][i]) == 1; i++) continue;
        if (i < 14) break;
        n++;
    }
    fclose(in);
    library = open_library(argv[1]);
    if (!library || n == 0) {
        fprintf(stderr, "cannot load %s or no inputs\n", argv[1]);
        return 2;
    }
    instantiate = (fmi2InstantiateTYPE *)symbol(library, "fmi2Instantiate");
    setup = (fmi2SetupExperimentTYPE *)symbol(library, "fmi2SetupExperiment");
    enter = (fmi2EnterInitializationModeTYPE *)symbol(library, "fmi2EnterInitializationMode");
    exit_initialization = (fmi2ExitInitializationModeTYPE *)symbol(library, "fmi2ExitInitializationMode");
    set_real = (fmi2SetRealTYPE *)symbol(library, "fmi2SetReal");
    get_real = (fmi2GetRealTYPE *)symbol(library, "fmi2GetReal");
    set_integer = (fmi2SetIntegerTYPE *)symbol(library, "fmi2SetInteger");
    set_string = (fmi2SetStringTYPE *)symbol(library, "fmi2SetString");
    do_step = (fmi2DoStepTYPE *)symbol(library, "fmi2DoStep");
    terminate = (fmi2TerminateTYPE *)symbol(library, "fmi2Terminate");
    free_instance = (fmi2FreeInstanceTYPE *)symbol(library, "fmi2FreeInstance");
    c = instantiate("controller", fmi2CoSimulation, argv[2], argv[3], &callbacks, fmi2False, fmi2True);
    if (!c) return 1;
    out = fopen(argv[9], "w");
    if (!out) return 2;
    failed |= check(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    failed |= check(enter(c), "fmi2EnterInitializationMode");
    failed |= check(set_integer(c, &trial_vr, 1, &trial), "fmi2SetInteger");
    failed |= check(set_string(c, memory_vr, 2, memories), "fmi2SetString");
    if (!late) failed |= check(set_real(c, input_vr, 14, inputs[0]), "fmi2SetReal");
    failed |= check(exit_initialization(c), "fmi2ExitInitializationMode");
    for (k = 0; k < n && !failed; k++) {
        if (k > 0) {
            failed |= check(do_step(c, (double)(k - 1) * step, step, fmi2True), "fmi2DoStep");
            failed |= check(set_real(c, input_vr, 14, inputs[k]), "fmi2SetReal");
        }
        failed |= check(get_real(c, output_vr, 14, outputs), "fmi2GetReal");
        for (i = 0; i < 14; i++) fprintf(out, i ? ",%.17g" : "%.17g", outputs[i]);
        fprintf(out, "\n");
        if (k == 0 && late) failed |= check(set_real(c, input_vr, 14, inputs[0]), "fmi2SetReal");
    }
    if (!failed) failed |= check(terminate(c), "fmi2Terminate");
    free_instance(c);
    fclose(out);
    return failed;
}
