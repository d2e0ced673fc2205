/* A minimal FMI 2.0 co-simulation host (gantry_cosim/fmi_host.py builds and drives it): loads two
 * native FMUs with dlopen, runs them coupled (Gauss-Seidel, the second unit first, inputs held,
 * as the crane scenarios do) and prints the named outputs at the end, so the tests prove the
 * FMUs with no engine installed, and the benchmark has a C floor to hold this master against.
 *
 *   fmi_host LIB0 GUID0 LIB1 GUID1 STOP STEP [set:U:T:VR:VALUE | link:U:VR:U:VR | out:U:VR | state] ...
 *
 * U: unit 0 or 1; T: r (Real), i (Integer), b (Boolean); link: from (U, VR) to (U, VR);
 * state: halfway through, each unit's FMU state is taken, serialised, read back and set (the
 * run must go on as if nothing happened).
 * Prints "steps N", "stepping S" (seconds of the step loop) and one line "U:VR VALUE" per out
 * (%.17g); exits 1 on any failed call. */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    void *library;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} Unit;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)category;
    if (status == fmi2OK || status == fmi2Warning)
        return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d] ", name, (int)status);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static void *symbol(void *library, const char *name)
{
    void *f = dlsym(library, name);
    if (!f) {
        fprintf(stderr, "missing %s\n", name);
        exit(1);
    }
    return f;
}

static void load(Unit *u, const char *path, const char *guid, const char *name)
{
    u->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!u->library) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        exit(1);
    }
    u->instantiate = symbol(u->library, "fmi2Instantiate");
    u->setup = symbol(u->library, "fmi2SetupExperiment");
    u->enter = symbol(u->library, "fmi2EnterInitializationMode");
    u->exit_init = symbol(u->library, "fmi2ExitInitializationMode");
    u->set_real = symbol(u->library, "fmi2SetReal");
    u->get_real = symbol(u->library, "fmi2GetReal");
    u->set_integer = symbol(u->library, "fmi2SetInteger");
    u->set_boolean = symbol(u->library, "fmi2SetBoolean");
    u->do_step = symbol(u->library, "fmi2DoStep");
    u->terminate = symbol(u->library, "fmi2Terminate");
    u->free_instance = symbol(u->library, "fmi2FreeInstance");
    u->get_state = symbol(u->library, "fmi2GetFMUstate");
    u->set_state = symbol(u->library, "fmi2SetFMUstate");
    u->free_state = symbol(u->library, "fmi2FreeFMUstate");
    u->state_size = symbol(u->library, "fmi2SerializedFMUstateSize");
    u->serialize = symbol(u->library, "fmi2SerializeFMUstate");
    u->deserialize = symbol(u->library, "fmi2DeSerializeFMUstate");
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    u->c = u->instantiate(name, fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!u->c) {
        fprintf(stderr, "fmi2Instantiate of %s failed\n", path);
        exit(1);
    }
}

#define CHECK(call)                                                                                                \
    do {                                                                                                           \
        if ((call) > fmi2Warning) {                                                                                \
            fprintf(stderr, "%s failed\n", #call);                                                                 \
            return 1;                                                                                              \
        }                                                                                                          \
    } while (0)

typedef struct {
    int from, to;
    fmi2ValueReference out, in;
} Link;

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: fmi_host LIB0 GUID0 LIB1 GUID1 STOP STEP [set:|link:|out:]...\n");
        return 2;
    }
    Unit units[2];
    load(&units[0], argv[1], argv[2], "unit0");
    load(&units[1], argv[3], argv[4], "unit1");
    const double stop = atof(argv[5]), h = atof(argv[6]);
    Link links[64];
    int n_links = 0, outs[64][2], n_outs = 0, round_trip = 0;
    for (int u = 0; u < 2; u++)
        CHECK(units[u].setup(units[u].c, fmi2False, 0.0, 0.0, fmi2True, stop));
    for (int a = 7; a < argc; a++) {
        int u, v, w, x;
        char type;
        double value;
        if (sscanf(argv[a], "set:%d:%c:%d:%lf", &u, &type, &v, &value) == 4) {
            const fmi2ValueReference vr = (fmi2ValueReference)v;
            if (type == 'r')
                CHECK(units[u].set_real(units[u].c, &vr, 1, &value));
            else if (type == 'i') {
                const fmi2Integer i = (fmi2Integer)value;
                CHECK(units[u].set_integer(units[u].c, &vr, 1, &i));
            } else {
                const fmi2Boolean b = value != 0.0;
                CHECK(units[u].set_boolean(units[u].c, &vr, 1, &b));
            }
        } else if (sscanf(argv[a], "link:%d:%d:%d:%d", &u, &v, &w, &x) == 4 && n_links < 64) {
            links[n_links++] = (Link){u, w, (fmi2ValueReference)v, (fmi2ValueReference)x};
        } else if (sscanf(argv[a], "out:%d:%d", &u, &v) == 2 && n_outs < 64) {
            outs[n_outs][0] = u, outs[n_outs][1] = v, n_outs++;
        } else if (!strcmp(argv[a], "state")) {
            round_trip = 1;
        } else {
            fprintf(stderr, "cannot read %s\n", argv[a]);
            return 2;
        }
    }
    for (int u = 0; u < 2; u++)
        CHECK(units[u].enter(units[u].c));
    const int order[2] = {1, 0};
    /* the inputs of unit `to` from the current outputs */
#define FEED(unit)                                                                                                   \
    for (int k = 0; k < n_links; k++)                                                                              \
        if (links[k].to == (unit)) {                                                                               \
            double value;                                                                                          \
            CHECK(units[links[k].from].get_real(units[links[k].from].c, &links[k].out, 1, &value));               \
            CHECK(units[unit].set_real(units[unit].c, &links[k].in, 1, &value));                                     \
        }
    for (int sweep = 0; sweep < 50; sweep++)          /* the coupled initial values, as the master sweeps */
        for (int o = 0; o < 2; o++) {
            FEED(order[o]);
        }
    for (int u = 0; u < 2; u++)
        CHECK(units[u].exit_init(units[u].c));
    const long steps = (long)(stop / h + 0.5);
    struct timespec start, end;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (long s = 0; s < steps; s++) {
        const double t = s * h;
        if (round_trip && s == steps / 2)
            for (int u = 0; u < 2; u++) {          /* take, serialise, read back and set the state */
                fmi2FMUstate state = NULL, copy = NULL;
                size_t size = 0;
                CHECK(units[u].get_state(units[u].c, &state));
                CHECK(units[u].state_size(units[u].c, state, &size));
                fmi2Byte *bytes = malloc(size);
                if (!bytes)
                    return 1;
                CHECK(units[u].serialize(units[u].c, state, bytes, size));
                CHECK(units[u].deserialize(units[u].c, bytes, size, &copy));
                CHECK(units[u].set_state(units[u].c, copy));
                free(bytes);
                CHECK(units[u].free_state(units[u].c, &copy));
                CHECK(units[u].free_state(units[u].c, &state));
            }
        for (int o = 0; o < 2; o++) {
            FEED(order[o]);
            CHECK(units[order[o]].do_step(units[order[o]].c, t, h, fmi2True));
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &end);
    printf("steps %ld\nstepping %.9f\n", steps, (end.tv_sec - start.tv_sec) + 1e-9 * (end.tv_nsec - start.tv_nsec));
    for (int k = 0; k < n_outs; k++) {
        double value;
        const fmi2ValueReference vr = (fmi2ValueReference)outs[k][1];
        CHECK(units[outs[k][0]].get_real(units[outs[k][0]].c, &vr, 1, &value));
        printf("%d:%d %.17g\n", outs[k][0], outs[k][1], value);
    }
    for (int u = 0; u < 2; u++) {
        units[u].terminate(units[u].c);
        units[u].free_instance(units[u].c);
    }
    return 0;
}
