/* A C host for FMI 3.0 co-simulation FMUs that loads, runs, frees, dlcloses and reloads them,
 * as long-lived tools do (the FMI 3.0 sibling of reload_host.c).
 *
 * usage: fmi3_host ROUNDS STEPS FMU...
 *   FMU = "UNZIPDIR|MODEL_ID|TOKEN|H|OUT_VR|IN_VR|IN_VALUE"  (an extracted FMU, its step size, one
 *         Float64 output, and one Float64 input with the value to set, IN_VR -1 for none)
 *
 * For each of ROUNDS rounds and each FMU i, with j = i + 1 (mod the number of FMUs): dlopen the
 * libraries of FMU i and FMU j (two FMUs alive at once), instantiate FMU i twice and FMU j once
 * (fmi3InstantiateCoSimulation with the resource path, as FMI 3.0 passes it: a native path
 * ending in '/'), enter and exit initialisation mode, then STEPS times set the input, fmi3DoStep
 * and get the output (a finite value, lastSuccessfulTime the end of the step), terminate, free,
 * and dlclose both libraries. Then each FMU is run once more and its library left loaded until
 * the process exits. Any status above fmi3Warning, a NULL instance, a non-finite output or a
 * wrong lastSuccessfulTime ends the host with exit code 3; otherwise it prints "ok N" (N
 * instances run) and returns 0 from main, so that everything a library left to run at exit runs.
 * fmi3DoStep's output flags are preset to true, so a layer that does not write them fails; with
 * FMI3_HOST_PRESET_FLAGS=0 in the environment they are preset to false and not checked (to see
 * how such a layer behaves further on: pythonfmu3's stock layer writes neither earlyReturn nor
 * eventHandlingNeeded).
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef struct {
    char dir[4096], id[256], token[256], lib[4608], resources[4200];
    double h, in_value;
    long in_vr;
    fmi3ValueReference out;
} Fmu;

typedef struct {
    void *lib;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3DoStepTYPE *step;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetFloat64TYPE *set_float64;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} Api;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status >= fmi3Warning) fprintf(stderr, "[%d:%s] %s\n", (int)status, category, message);
}

#define FAIL(...) do { fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); exit(3); } while (0)

static void parse(const char *arg, Fmu *f) {
    char buf[8192];
    snprintf(buf, sizeof buf, "%s", arg);
    char *dir = strtok(buf, "|"), *id = strtok(NULL, "|"), *token = strtok(NULL, "|"), *h = strtok(NULL, "|"),
         *out = strtok(NULL, "|"), *in = strtok(NULL, "|"), *value = strtok(NULL, "|");
    if (!value) FAIL("bad FMU argument: %s", arg);
    snprintf(f->dir, sizeof f->dir, "%s", dir);
    snprintf(f->id, sizeof f->id, "%s", id);
    snprintf(f->token, sizeof f->token, "%s", token);
    snprintf(f->lib, sizeof f->lib, "%s/binaries/x86_64-linux/%s.so", dir, id);
    snprintf(f->resources, sizeof f->resources, "%s/resources/", dir);
    f->h = atof(h);
    f->out = (fmi3ValueReference)atol(out);
    f->in_vr = atol(in);
    f->in_value = atof(value);
}

#define SYM(field, name) if (!(a.field = dlsym(a.lib, name))) FAIL("%s: no %s", f->lib, name);

static Api load(const Fmu *f) {
    Api a;
    if (!(a.lib = dlopen(f->lib, RTLD_NOW | RTLD_LOCAL))) FAIL("dlopen: %s", dlerror());
    SYM(instantiate, "fmi3InstantiateCoSimulation") SYM(enter, "fmi3EnterInitializationMode")
    SYM(exit_init, "fmi3ExitInitializationMode") SYM(step, "fmi3DoStep") SYM(get_float64, "fmi3GetFloat64")
    SYM(set_float64, "fmi3SetFloat64") SYM(terminate, "fmi3Terminate") SYM(free_instance, "fmi3FreeInstance")
    return a;
}

#define CHECK(call, what) do { fmi3Status s_ = (call); \
    if (s_ > fmi3Warning) FAIL("%s %s: status %d", f->id, what, (int)s_); } while (0)

static fmi3Instance start(const Api *a, const Fmu *f, const char *name) {
    fmi3Instance c = a->instantiate(name, f->token, f->resources, fmi3False, fmi3False, fmi3False, fmi3False,
                                    NULL, 0, NULL, logger, NULL);
    if (!c) FAIL("%s: fmi3InstantiateCoSimulation returned NULL", f->id);
    CHECK(a->enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    CHECK(a->exit_init(c), "fmi3ExitInitializationMode");
    return c;
}

static int preset_flags = 1;

static void run(const Api *a, const Fmu *f, fmi3Instance c, long steps) {
    for (long k = 0; k < steps; k++) {
        if (f->in_vr >= 0) {
            fmi3ValueReference in = (fmi3ValueReference)f->in_vr;
            CHECK(a->set_float64(c, &in, 1, &f->in_value, 1), "fmi3SetFloat64");
        }
        fmi3Boolean event = preset_flags, terminate = preset_flags, early = preset_flags;
        fmi3Float64 last = -1.0;
        CHECK(a->step(c, k * f->h, f->h, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep");
        if ((preset_flags && (event || terminate || early)) || fabs(last - (k + 1) * f->h) > 1e-12 * (k + 1))
            FAIL("%s: fmi3DoStep flags %d %d %d, lastSuccessfulTime %g", f->id, event, terminate, early, last);
        fmi3Float64 y;
        CHECK(a->get_float64(c, &f->out, 1, &y, 1), "fmi3GetFloat64");
        if (!isfinite(y)) FAIL("%s: output %u is %g", f->id, f->out, y);
    }
}

static void stop(const Api *a, const Fmu *f, fmi3Instance c) {
    CHECK(a->terminate(c), "fmi3Terminate");
    a->free_instance(c);
}

typedef fmi3Instance Instance;
#include "host_rounds.h"

int main(int argc, char **argv) {
    if (argc < 4) FAIL("usage: fmi3_host ROUNDS STEPS FMU...");
    const char *preset = getenv("FMI3_HOST_PRESET_FLAGS");
    preset_flags = !(preset && strcmp(preset, "0") == 0);
    long rounds = atol(argv[1]), steps = atol(argv[2]), n = argc - 3;
    Fmu *fmus = calloc((size_t)n, sizeof *fmus);
    for (long i = 0; i < n; i++) parse(argv[3 + i], &fmus[i]);
    long instances = run_rounds(rounds, steps, fmus, n);
    free(fmus);
    printf("ok %ld\n", instances);
    return 0;
}
