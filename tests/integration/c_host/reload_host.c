/* A C host that loads, runs, frees, dlcloses and reloads FMUs, as long-lived tools do.
 *
 * usage: reload_host ROUNDS STEPS FMU...
 *   FMU = "UNZIPDIR|MODEL_ID|GUID|H|OUT_VR"  (an extracted FMU, its step size and one Real output)
 *
 * For each of ROUNDS rounds and each FMU i, with j = i + 1 (mod the number of FMUs): dlopen
 * the libraries of FMU i and FMU j (two FMUs alive at once), instantiate FMU i twice and FMU j
 * once, initialise all three, step each STEPS times, read the output, terminate, free, and
 * dlclose both libraries. Then each FMU is run once more and its library left loaded until
 * the process exits (a host that never unloads). Any status above fmi2Warning, a NULL instance or a non-finite output
 * ends the host with exit code 3; otherwise it prints "ok N" (N instances run) and returns 0
 * from main, so that everything a library left to run at exit runs.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    char dir[4096], id[256], guid[256], lib[4608], uri[4200];
    double h;
    fmi2ValueReference out;
} Fmu;

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2GetRealTYPE *get_real;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Api;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    if (status < fmi2Warning) return;
    va_start(ap, message);
    fprintf(stderr, "[%s:%d:%s] ", name, (int)status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

#define FAIL(...) do { fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); exit(3); } while (0)

static void parse(const char *arg, Fmu *f) {
    char buf[8192];
    snprintf(buf, sizeof buf, "%s", arg);
    char *dir = strtok(buf, "|"), *id = strtok(NULL, "|"), *guid = strtok(NULL, "|"), *h = strtok(NULL, "|"),
         *out = strtok(NULL, "|");
    if (!out) FAIL("bad FMU argument: %s", arg);
    snprintf(f->dir, sizeof f->dir, "%s", dir);
    snprintf(f->id, sizeof f->id, "%s", id);
    snprintf(f->guid, sizeof f->guid, "%s", guid);
    snprintf(f->lib, sizeof f->lib, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(f->uri, sizeof f->uri, "file://%s/resources", dir);
    f->h = atof(h);
    f->out = (fmi2ValueReference)atol(out);
}

#define SYM(field, name) if (!(a.field = dlsym(a.lib, name))) FAIL("%s: no %s", f->lib, name);

static Api load(const Fmu *f) {
    Api a;
    if (!(a.lib = dlopen(f->lib, RTLD_NOW | RTLD_LOCAL))) FAIL("dlopen: %s", dlerror());
    SYM(instantiate, "fmi2Instantiate") SYM(setup, "fmi2SetupExperiment")
    SYM(enter, "fmi2EnterInitializationMode") SYM(exit_init, "fmi2ExitInitializationMode")
    SYM(step, "fmi2DoStep") SYM(get_real, "fmi2GetReal") SYM(terminate, "fmi2Terminate")
    SYM(free_instance, "fmi2FreeInstance")
    return a;
}

#define CHECK(call, what) do { fmi2Status s_ = (call); \
    if (s_ > fmi2Warning) FAIL("%s %s: status %d", f->id, what, (int)s_); } while (0)

static fmi2Component start(const Api *a, const Fmu *f, const char *name) {
    fmi2Component c = a->instantiate(name, fmi2CoSimulation, f->guid, f->uri, &callbacks, fmi2False, fmi2False);
    if (!c) FAIL("%s: fmi2Instantiate returned NULL", f->id);
    CHECK(a->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    CHECK(a->enter(c), "fmi2EnterInitializationMode");
    CHECK(a->exit_init(c), "fmi2ExitInitializationMode");
    return c;
}

static void run(const Api *a, const Fmu *f, fmi2Component c, long steps) {
    for (long k = 0; k < steps; k++) CHECK(a->step(c, k * f->h, f->h, fmi2True), "fmi2DoStep");
    fmi2Real y;
    CHECK(a->get_real(c, &f->out, 1, &y), "fmi2GetReal");
    if (!isfinite(y)) FAIL("%s: output %u is %g", f->id, f->out, y);
}

static void stop(const Api *a, const Fmu *f, fmi2Component c) {
    CHECK(a->terminate(c), "fmi2Terminate");
    a->free_instance(c);
}

typedef fmi2Component Instance;
#include "host_rounds.h"

int main(int argc, char **argv) {
    if (argc < 4) FAIL("usage: reload_host ROUNDS STEPS FMU...");
    long rounds = atol(argv[1]), steps = atol(argv[2]), n = argc - 3;
    Fmu *fmus = calloc((size_t)n, sizeof *fmus);
    for (long i = 0; i < n; i++) parse(argv[3 + i], &fmus[i]);
    long instances = run_rounds(rounds, steps, fmus, n);
    free(fmus);
    printf("ok %ld\n", instances);
    return 0;
}
