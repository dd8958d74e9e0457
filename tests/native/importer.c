/*
 * A plain C FMI 2.0 co-simulation importer for the tests (no Python, no fmpy).
 *
 *   importer BINARY RESOURCES_URI GUID STEPS STEP VR_VELOCITY VR_FREQUENCY
 *            VELOCITY FREQUENCY VR_OUT...
 *
 * Instantiates the FMU binary, initialises it, steps it STEPS times of STEP
 * seconds with velocity(t_n) = VELOCITY * sin(2 pi FREQUENCY t_n) and the
 * frequency input FREQUENCY, and prints every output after each step with
 * 17 significant digits. Log messages go to stdout as "LOG <status> <text>".
 * Halfway it rolls one step back as a master would: takes the FMU's state and
 * serializes it, steps, restores the state and steps again, then deserializes
 * the bytes and steps a third time; the three outputs must agree bit for bit
 * ("state <bytes> ok"), and bytes that are no state must be refused with
 * fmi2Error ("state garbage refused"). The run then continues as without the
 * rollback. Exit status: 0 done, 3 fmi2Instantiate returned NULL, 4 a call
 * failed, 5 a restored state did not continue bit for bit.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} callbacks_t;

static void logger(void *env, const char *name, int status, const char *category,
                   const char *message, ...)
{
    (void)env; (void)category;
    char text[32768];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    printf("LOG %d %s: %s\n", status, name, text);
}

#define GET(name) void *name##_p = dlsym(lib, #name); if (!name##_p) { \
    printf("missing %s\n", #name); return 4; }

int main(int argc, char **argv)
{
    if (argc < 11) { fprintf(stderr, "usage: see the source\n"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("dlopen failed: %s\n", dlerror()); return 4; }
    GET(fmi2Instantiate) GET(fmi2SetupExperiment) GET(fmi2EnterInitializationMode)
    GET(fmi2ExitInitializationMode) GET(fmi2SetReal) GET(fmi2GetReal) GET(fmi2DoStep)
    GET(fmi2Terminate) GET(fmi2FreeInstance) GET(fmi2GetVersion)
    GET(fmi2GetFMUstate) GET(fmi2SetFMUstate) GET(fmi2FreeFMUstate)
    GET(fmi2SerializedFMUstateSize) GET(fmi2SerializeFMUstate) GET(fmi2DeSerializeFMUstate)
    fmi2Component (*instantiate)(const char *, int, const char *, const char *,
                                 const callbacks_t *, int, int) = fmi2Instantiate_p;
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double) = fmi2SetupExperiment_p;
    fmi2Status (*enter)(fmi2Component) = fmi2EnterInitializationMode_p;
    fmi2Status (*exitinit)(fmi2Component) = fmi2ExitInitializationMode_p;
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t,
                           const double *) = fmi2SetReal_p;
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t,
                           double *) = fmi2GetReal_p;
    fmi2Status (*do_step)(fmi2Component, double, double, int) = fmi2DoStep_p;
    fmi2Status (*terminate)(fmi2Component) = fmi2Terminate_p;
    void (*free_instance)(fmi2Component) = fmi2FreeInstance_p;
    const char *(*version)(void) = fmi2GetVersion_p;
    fmi2Status (*get_state)(fmi2Component, void **) = fmi2GetFMUstate_p;
    fmi2Status (*set_state)(fmi2Component, void *) = fmi2SetFMUstate_p;
    fmi2Status (*free_state)(fmi2Component, void **) = fmi2FreeFMUstate_p;
    fmi2Status (*state_size)(fmi2Component, void *, size_t *) = fmi2SerializedFMUstateSize_p;
    fmi2Status (*serialize)(fmi2Component, void *, char *, size_t) = fmi2SerializeFMUstate_p;
    fmi2Status (*deserialize)(fmi2Component, const char *, size_t, void **) =
        fmi2DeSerializeFMUstate_p;
    printf("version %s\n", version());

    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("hole", 1, argv[3], argv[2], &cb, 0, 1);
    if (c == NULL) { printf("instantiate returned NULL\n"); dlclose(lib); return 3; }
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference in[2] = {(fmi2ValueReference)atoi(argv[6]),
                                (fmi2ValueReference)atoi(argv[7])};
    double amplitude = atof(argv[8]), frequency = atof(argv[9]);
    int nout = argc - 10;
    fmi2ValueReference out[64];
    double values[64];
    for (int i = 0; i < nout && i < 64; ++i) out[i] = (fmi2ValueReference)atoi(argv[10 + i]);
    if (setup(c, 0, 0.0, 0.0, 0, 0.0) > 1 || enter(c) > 1) return 4;
    double f_in[2] = {0.0, frequency};
    if (set_real(c, in, 2, f_in) > 1 || exitinit(c) > 1) return 4;
    for (int n = 0; n < steps; ++n) {
        double t = n * h;
        double u[2] = {amplitude * sin(2.0 * M_PI * frequency * t), frequency};
        if (n == steps / 2) {              /* roll this step back twice */
            void *state = NULL, *again = NULL;
            size_t size = 0;
            double first[64], second[64];
            if (get_state(c, &state) > 1 || state_size(c, state, &size) > 1) return 4;
            char *bytes = malloc(size);
            if (!bytes || serialize(c, state, bytes, size) > 1) return 4;
            if (set_real(c, in, 2, u) > 1 || do_step(c, t, h, 1) > 1
                || get_real(c, out, (size_t)nout, first) > 1) return 4;
            if (set_state(c, state) > 1 || set_real(c, in, 2, u) > 1 || do_step(c, t, h, 1) > 1
                || get_real(c, out, (size_t)nout, second) > 1) return 4;
            if (memcmp(first, second, (size_t)nout * sizeof(double))) return 5;
            if (deserialize(c, bytes, size, &again) > 1 || set_state(c, again) > 1) return 4;
            printf("state %zu ok\n", size);
            char garbage[] = "not an FMU state";
            void *none = NULL;
            if (deserialize(c, garbage, sizeof garbage, &none) != 3 || none != NULL) return 5;
            printf("state garbage refused\n");
            if (free_state(c, &state) > 1 || free_state(c, &again) > 1) return 4;
            free(bytes);
            if (set_real(c, in, 2, u) > 1 || do_step(c, t, h, 1) > 1) return 4;
            if (get_real(c, out, (size_t)nout, values) > 1) return 4;
            if (memcmp(first, values, (size_t)nout * sizeof(double))) return 5;
        } else {
            if (set_real(c, in, 2, u) > 1 || do_step(c, t, h, 1) > 1) return 4;
            if (get_real(c, out, (size_t)nout, values) > 1) return 4;
        }
        printf("step %d", n);
        for (int i = 0; i < nout; ++i) printf(" %.17g", values[i]);
        printf("\n");
    }
    terminate(c);
    free_instance(c);
    dlclose(lib);
    printf("done\n");
    return 0;
}
