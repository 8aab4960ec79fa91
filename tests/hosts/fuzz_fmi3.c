/* Random FMI 3.0 call sequences against an FMU compiled from its sources, for a build with sanitizers.
 *
 *     fuzz_fmi3 SEQUENCES SEED
 *
 * As fuzz_fmi2 (see there) for the FMI 3.0 API: array variables with random nValues, the types the FMU
 * has none of, the functions it does not provide, and NULL outputs of fmi3DoStep.
 */
#include <stdio.h>
#include <stdlib.h>

#include "fmi3Functions.h"
#include "variables.h"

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

static void logger(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message) {
    char text[4096];
    (void)environment;
    (void)status;
    (void)category;
    snprintf(text, sizeof(text), "%s", message);
    messages++;
}

static void round_trip(fmi3Instance c, fmi3FMUState saved) {
    size_t size = 0, i;
    fmi3Byte *bytes;
    fmi3FMUState copy = NULL;
    if (!saved || fmi3SerializedFMUStateSize(c, saved, &size) != fmi3OK) return;
    bytes = (fmi3Byte *)malloc(size);
    if (bytes && fmi3SerializeFMUState(c, saved, bytes, size) == fmi3OK) {
        if (draw() % 2) bytes[draw() % size] ^= (fmi3Byte)(1u << (draw() % 8));
        if (draw() % 3 == 0)
            for (i = 0; i < size; i++) bytes[i] = (fmi3Byte)draw();
        if (fmi3DeserializeFMUState(c, bytes, size - (draw() % 4 == 0), &copy) == fmi3OK) {
            if (fmi3SetFMUState(c, copy) == fmi3OK) restored++;
            fmi3FreeFMUState(c, &copy);
        }
    }
    free(bytes);
}

static void random_call(fmi3Instance c, fmi3FMUState saved[2], double *time) {
    fmi3ValueReference vr[4];
    fmi3Float64 reals[64];
    fmi3Int32 integers[64];
    fmi3Boolean booleans[64], a, b, e;
    fmi3Float32 floats[64];
    fmi3String strings[64];
    size_t count;
    const char *categories[2] = {"logInfo", draw() % 2 ? "unknown" : "logStatusError"};
    const size_t nvr = draw() % 5, nValues = draw() % 30;
    size_t i;
    for (i = 0; i < 4; i++) vr[i] = draw() % 420;
    for (i = 0; i < 64; i++) {
        reals[i] = value();
        integers[i] = (int)(draw() % 5) - 1;
        booleans[i] = draw() % 2 != 0;
    }
    switch (draw() % 22) {
    case 0: fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, draw() % 2 != 0, value()); *time = 0.0; break;
    case 1: fmi3ExitInitializationMode(c); break;
    case 2:
    case 3:
        if (fmi3DoStep(c, *time, 1e-3, fmi3True, &a, &b, draw() % 8 ? &e : NULL, reals) == fmi3OK) {
            *time += 1e-3;
            steps++;
        }
        break;
    case 4: fmi3GetFloat64(c, vr, nvr, reals, nValues); break;
    case 5: fmi3SetFloat64(c, vr, nvr, reals, nValues); break;
    case 6: fmi3GetInt32(c, vr, nvr, integers, nValues); break;
    case 7: fmi3SetInt32(c, vr, nvr, integers, nValues); break;
    case 8: fmi3GetBoolean(c, vr, nvr, booleans, nValues); break;
    case 9: fmi3SetBoolean(c, vr, nvr, booleans, nValues); break;
    case 10:
        fmi3GetString(c, vr, nvr, strings, nValues);
        fmi3GetFloat32(c, vr, nvr, floats, nValues);
        break;
    case 11: fmi3GetFMUState(c, &saved[draw() % 2]); break;
    case 12:
        if (draw() % 4) fmi3SetFMUState(c, saved[draw() % 2]);
        else fmi3FreeFMUState(c, &saved[draw() % 2]);
        break;
    case 13: round_trip(c, saved[draw() % 2]); break;
    case 14: fmi3Reset(c); *time = 0.0; break;
    case 15: fmi3Terminate(c); break;
    case 16: fmi3SetTime(c, value()); break;
    case 17: fmi3SetContinuousStates(c, reals, N_STATES + (draw() % 3 == 0)); break;
    case 18:
        fmi3GetContinuousStateDerivatives(c, reals, N_STATES);
        fmi3GetContinuousStates(c, reals, N_STATES);
        fmi3GetNominalsOfContinuousStates(c, reals, N_STATES);
        fmi3GetNumberOfContinuousStates(c, draw() % 4 ? &count : NULL);
        fmi3GetEventIndicators(c, reals, draw() % 2);
        break;
    case 19:
        fmi3EnterEventMode(c);
        fmi3UpdateDiscreteStates(c, &a, NULL, NULL, NULL, NULL, NULL);
        fmi3EnterContinuousTimeMode(c);
        fmi3CompletedIntegratorStep(c, fmi3True, &a, draw() % 4 ? &b : NULL);
        break;
    case 20:
        fmi3EnterConfigurationMode(c);
        fmi3EnterStepMode(c);
        fmi3GetDirectionalDerivative(c, vr, nvr, vr, nvr, reals, nvr, reals, nvr);
        break;
    default:
        fmi3SetDebugLogging(c, draw() % 2 != 0, draw() % 3, categories);
        fmi3GetFloat64(c, NULL, 1, NULL, 1);
        break;
    }
}

int main(int argc, char **argv) {
    const long sequences = argc > 2 ? atol(argv[1]) : 0;
    long k;
    if (argc < 3) {
        fprintf(stderr, "usage: fuzz_fmi3 SEQUENCES SEED\n");
        return 2;
    }
    state = 0x9E3779B97F4A7C15ull ^ (unsigned long long)atol(argv[2]);
    for (k = 0; k < sequences; k++) {
        const int model_exchange = draw() % 3 == 0;
        const fmi3Boolean logging = draw() % 2 != 0;
        fmi3Instance c = model_exchange
                             ? fmi3InstantiateModelExchange("fuzz", MODEL_GUID, NULL, fmi3False, logging, NULL, logger)
                             : fmi3InstantiateCoSimulation("fuzz", MODEL_GUID, NULL, fmi3False, logging, fmi3False,
                                                           fmi3False, NULL, 0, NULL, logger, NULL);
        fmi3FMUState saved[2] = {NULL, NULL};
        double time = 0.0;
        int i;
        const int calls = 5 + (int)(draw() % 40);
        if (!c) continue;
        if (draw() % 10 < 7) {
            fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
            if (fmi3ExitInitializationMode(c) == fmi3OK) initialized++;
            if (model_exchange) {
                fmi3UpdateDiscreteStates(c, NULL, NULL, NULL, NULL, NULL, NULL);
                fmi3EnterContinuousTimeMode(c);
            }
        }
        for (i = 0; i < calls; i++) random_call(c, saved, &time);
        fmi3FreeFMUState(c, &saved[0]);
        fmi3FreeFMUState(c, &saved[1]);
        fmi3FreeInstance(c);
    }
    printf("sequences %ld messages %ld initialized %ld steps %ld restored %ld\n", sequences, messages, initialized,
           steps, restored);
    return 0;
}
