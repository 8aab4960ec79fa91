/* Random FMI 2.0 call sequences against an FMU compiled from its sources, for a build with sanitizers.
 *
 *     fuzz_fmi2 SEQUENCES SEED [REFERENCE]
 *
 * Each sequence instantiates the FMU (Model Exchange or Co-Simulation), most often initializes it (with
 * REFERENCE as its `reference` parameter where the FMU has one), then makes up to 45 random calls: any
 * function in any mode, random value references, counts and values, NULL arguments, FMU states taken,
 * set, freed, serialized, corrupted and deserialized. Every call must return; a memory error, undefined
 * behaviour or a leak stops the program through the sanitizers. Prints how deep the sequences went.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "variables.h"

#ifndef N_STATES
#define N_STATES 14 /* a Co-Simulation-only FMU: the calls are refused whatever the size */
#endif

static unsigned long long state;
static unsigned draw(void) { /* xorshift64 */
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return (unsigned)(state >> 11);
}

static double value(void) {
    static const double values[] = {0.0, 1.0, -1.0, 1e-3, 2.5, -1e300, 1e300, 7.0};
    return values[draw() % 8];
}

static long messages, initialized, steps, restored;

static void logger(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[4096];
    va_list args;
    (void)environment;
    (void)name;
    (void)status;
    (void)category;
    va_start(args, message);
    vsnprintf(text, sizeof(text), message, args); /* FMI 2.0 messages are formats */
    va_end(args);
    messages++;
}

static void round_trip(fmi2Component c, fmi2FMUstate saved) {
    size_t size = 0, i;
    char *bytes;
    fmi2FMUstate copy = NULL;
    if (!saved || fmi2SerializedFMUstateSize(c, saved, &size) != fmi2OK) return;
    bytes = (char *)malloc(size);
    if (bytes && fmi2SerializeFMUstate(c, saved, bytes, size) == fmi2OK) {
        if (draw() % 2) bytes[draw() % size] ^= (char)(1u << (draw() % 8));
        if (draw() % 3 == 0)
            for (i = 0; i < size; i++) bytes[i] = (char)draw();
        if (fmi2DeSerializeFMUstate(c, bytes, size - (draw() % 4 == 0), &copy) == fmi2OK) {
            if (fmi2SetFMUstate(c, copy) == fmi2OK) restored++;
            fmi2FreeFMUstate(c, &copy);
        }
    }
    free(bytes);
}

static void initialize(fmi2Component c, fmi2Type type, const char *reference) {
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
#ifdef VR_REFERENCE
    {
        const fmi2ValueReference vr = VR_REFERENCE;
        if (reference) fmi2SetString(c, &vr, 1, &reference);
    }
#else
    (void)reference;
#endif
    if (fmi2ExitInitializationMode(c) == fmi2OK) initialized++;
    if (type == fmi2ModelExchange) {
        fmi2EventInfo info;
        fmi2NewDiscreteStates(c, &info);
        fmi2EnterContinuousTimeMode(c);
    }
}

static void random_call(fmi2Component c, fmi2FMUstate saved[2], double *time) {
    fmi2ValueReference vr[4];
    fmi2Real reals[N_STATES + 2];
    fmi2Integer integers[4];
    fmi2String strings[4] = {"", "x", NULL, "%s%n"};
    fmi2Boolean a, b;
    fmi2EventInfo info;
    const char *categories[2] = {"logInfo", draw() % 2 ? "unknown" : "logStatusError"};
    const size_t nvr = draw() % 5;
    size_t i;
    for (i = 0; i < 4; i++) {
        vr[i] = draw() % 420;
        integers[i] = (int)(draw() % 5) - 1;
    }
    for (i = 0; i < N_STATES + 2; i++) reals[i] = value();
    switch (draw() % 24) {
    case 0: fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, (fmi2Boolean)(draw() % 2), value()); *time = 0.0; break;
    case 1: fmi2EnterInitializationMode(c); break;
    case 2: fmi2ExitInitializationMode(c); break;
    case 3:
    case 4:
        if (fmi2DoStep(c, *time, 1e-3, fmi2True) == fmi2OK) {
            *time += 1e-3;
            steps++;
        }
        break;
    case 5: fmi2GetReal(c, vr, nvr, reals); break;
    case 6: fmi2SetReal(c, vr, nvr, reals); break;
    case 7: fmi2GetInteger(c, vr, nvr, integers); break;
    case 8: fmi2SetInteger(c, vr, nvr, integers); break;
    case 9: fmi2GetBoolean(c, vr, nvr, integers); break;
    case 10: fmi2SetBoolean(c, vr, nvr, integers); break;
    case 11: fmi2GetString(c, vr, nvr, strings); break;
    case 12: fmi2SetString(c, vr, nvr, strings); break;
    case 13: fmi2GetFMUstate(c, &saved[draw() % 2]); break;
    case 14:
        if (draw() % 4) fmi2SetFMUstate(c, saved[draw() % 2]);
        else fmi2FreeFMUstate(c, &saved[draw() % 2]);
        break;
    case 15: round_trip(c, saved[draw() % 2]); break;
    case 16: fmi2Reset(c); *time = 0.0; break;
    case 17: fmi2Terminate(c); break;
    case 18: fmi2SetTime(c, value()); break;
    case 19: fmi2SetContinuousStates(c, reals, N_STATES + (draw() % 3 == 0)); break;
    case 20:
        fmi2GetDerivatives(c, reals, N_STATES);
        fmi2GetContinuousStates(c, reals, N_STATES);
        fmi2GetNominalsOfContinuousStates(c, reals, N_STATES);
        fmi2GetEventIndicators(c, reals, draw() % 2);
        break;
    case 21:
        fmi2EnterEventMode(c);
        fmi2NewDiscreteStates(c, draw() % 4 ? &info : NULL);
        fmi2EnterContinuousTimeMode(c);
        break;
    case 22:
        fmi2CompletedIntegratorStep(c, fmi2True, &a, draw() % 4 ? &b : NULL);
        fmi2GetRealStatus(c, fmi2LastSuccessfulTime, reals);
        fmi2GetBooleanStatus(c, fmi2Terminated, &a);
        break;
    default:
        fmi2SetDebugLogging(c, (fmi2Boolean)(draw() % 2), draw() % 3, categories);
        fmi2GetReal(c, NULL, 1, NULL);
        break;
    }
}

int main(int argc, char **argv) {
    const long sequences = argc > 2 ? atol(argv[1]) : 0;
    const char *reference = argc > 3 ? argv[3] : NULL;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    long k;
    if (argc < 3) {
        fprintf(stderr, "usage: fuzz_fmi2 SEQUENCES SEED [REFERENCE]\n");
        return 2;
    }
    state = 0x9E3779B97F4A7C15ull ^ (unsigned long long)atol(argv[2]);
    for (k = 0; k < sequences; k++) {
        const fmi2Type type = draw() % 3 == 0 ? fmi2ModelExchange : fmi2CoSimulation;
        fmi2Component c = fmi2Instantiate("fuzz", type, MODEL_GUID, NULL, &callbacks, fmi2False,
                                          (fmi2Boolean)(draw() % 2));
        fmi2FMUstate saved[2] = {NULL, NULL};
        double time = 0.0;
        int i;
        const int calls = 5 + (int)(draw() % 40);
        if (!c) continue; /* Model Exchange of a Co-Simulation-only FMU */
        if (draw() % 10 < 7) initialize(c, type, reference);
        for (i = 0; i < calls; i++) random_call(c, saved, &time);
        fmi2FreeFMUstate(c, &saved[0]);
        fmi2FreeFMUstate(c, &saved[1]);
        fmi2FreeInstance(c);
    }
    printf("sequences %ld messages %ld initialized %ld steps %ld restored %ld\n", sequences, messages, initialized,
           steps, restored);
    return 0;
}
