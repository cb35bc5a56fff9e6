/* An FMI 2.0 C host that saves an FMU state and restores it into a fresh instance, in this
 * process (get, free the instance, instantiate, set) or in another (serialised into a file,
 * deserialised by a new process), as fmusim does; and the run that simply continues, to compare
 * with. The modes, arguments and output are in state_host.h. Compiled against the FMI 2.0
 * headers of cosim/fmi2_export.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define FAIL(...) do { fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); exit(3); } while (0)

typedef fmi2Component Inst;
typedef fmi2FMUstate State;

#include "state_host.h"

static struct {
    void *lib;
    const char *token, *uri;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *step;
    fmi2GetRealStatusTYPE *real_status;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} api;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s:%d:%s] ", name, (int)status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) FAIL("%s: status %d", #call, (int)s_); } while (0)
#define SYM(field, name) if (!(api.field = (void *)dlsym(api.lib, name))) FAIL("no %s", name);

static void set_paths(Run *r, const char *dir, const char *id) {
    snprintf(r->lib, sizeof r->lib, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(r->uri, sizeof r->uri, "file://%s/resources", dir);
}

static void load(const Run *r) {
    if (!(api.lib = dlopen(r->lib, RTLD_NOW | RTLD_LOCAL))) FAIL("dlopen: %s", dlerror());
    api.token = r->token;
    api.uri = r->uri;
    SYM(instantiate, "fmi2Instantiate") SYM(setup, "fmi2SetupExperiment") SYM(enter, "fmi2EnterInitializationMode")
    SYM(exit_init, "fmi2ExitInitializationMode") SYM(set_real, "fmi2SetReal") SYM(get_real, "fmi2GetReal")
    SYM(step, "fmi2DoStep") SYM(real_status, "fmi2GetRealStatus") SYM(get_state, "fmi2GetFMUstate")
    SYM(set_state, "fmi2SetFMUstate") SYM(free_state, "fmi2FreeFMUstate") SYM(size, "fmi2SerializedFMUstateSize")
    SYM(serialize, "fmi2SerializeFMUstate") SYM(deserialize, "fmi2DeSerializeFMUstate")
    SYM(terminate, "fmi2Terminate") SYM(free_instance, "fmi2FreeInstance")
}

static Inst fresh(const Run *r, const char *name) {
    (void)r;
    Inst c = api.instantiate(name, fmi2CoSimulation, api.token, api.uri, &callbacks, fmi2False, fmi2False);
    if (!c) FAIL("fmi2Instantiate returned NULL");
    return c;
}

static Inst started(const Run *r, const char *name) {
    Inst c = fresh(r, name);
    CHECK(api.setup(c, fmi2False, 0.0, r->t0, fmi2False, 0.0));
    CHECK(api.enter(c));
    CHECK(api.exit_init(c));
    return c;
}

static void set_inputs(Inst c, const unsigned vr[], const double v[], size_t n) { CHECK(api.set_real(c, vr, n, v)); }
static void get_outputs(Inst c, const unsigned vr[], double out[], size_t n) { CHECK(api.get_real(c, vr, n, out)); }

static void step(Inst c, double t, double h, double *last) {
    (void)last;
    CHECK(api.step(c, t, h, fmi2True));
}

static void print_last(Inst c, double last) {
    (void)last;
    fmi2Real t;
    CHECK(api.real_status(c, fmi2LastSuccessfulTime, &t));
    printf("%a", t);
}

static State get_state(Inst c) {
    State s = NULL;
    CHECK(api.get_state(c, &s));
    return s;
}

static void set_state(Inst c, State s) { CHECK(api.set_state(c, s)); }
static void free_state(Inst c, State s) { CHECK(api.free_state(c, &s)); }

static void save_state(Inst c, State s, const char *file) {
    size_t n = 0;
    CHECK(api.size(c, s, &n));
    fmi2Byte *bytes = malloc(n ? n : 1);
    CHECK(api.serialize(c, s, bytes, n));
    FILE *f = fopen(file, "wb");
    if (!f || fwrite(bytes, 1, n, f) != n || fclose(f)) FAIL("cannot write %s", file);
    free(bytes);
}

static State load_state(Inst c, const char *file) {
    FILE *f = fopen(file, "rb");
    if (!f) FAIL("cannot read %s", file);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    fmi2Byte *bytes = malloc(n > 0 ? (size_t)n : 1);
    if (n < 0 || fread(bytes, 1, (size_t)n, f) != (size_t)n) FAIL("cannot read %s", file);
    fclose(f);
    State s = NULL;
    CHECK(api.deserialize(c, bytes, (size_t)n, &s));
    free(bytes);
    return s;
}

static void stop(Inst c) {
    CHECK(api.terminate(c));
    api.free_instance(c);
}

int main(int argc, char **argv) { return state_main(argc, argv); }
