/* An FMI 3.0 C host that saves an FMU state and restores it into a fresh instance, in this
 * process (get, free the instance, instantiate, set) or in another (serialised into a file,
 * deserialised by a new process), as fmusim does; and the run that simply continues, to compare
 * with: the FMI 3.0 sibling of state_host2.c. The modes, arguments and output are in
 * state_host.h. Compiled against the FMI 3.0 headers of cosim/fmi3_export; the resource path is
 * passed as FMI 3.0 passes it, a native path ending in '/'.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define FAIL(...) do { fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); exit(3); } while (0)

typedef fmi3Instance Inst;
typedef fmi3FMUState State;

#include "state_host.h"

static struct {
    void *lib;
    const char *token, *resources;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetFloat64TYPE *get_float64;
    fmi3DoStepTYPE *step;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} api;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d:%s] %s\n", (int)status, category, message);
}

#define CHECK(call) do { fmi3Status s_ = (call); if (s_ > fmi3Warning) FAIL("%s: status %d", #call, (int)s_); } while (0)
#define SYM(field, name) if (!(api.field = (void *)dlsym(api.lib, name))) FAIL("no %s", name);

static void set_paths(Run *r, const char *dir, const char *id) {
    snprintf(r->lib, sizeof r->lib, "%s/binaries/x86_64-linux/%s.so", dir, id);
    snprintf(r->uri, sizeof r->uri, "%s/resources/", dir);
}

static void load(const Run *r) {
    if (!(api.lib = dlopen(r->lib, RTLD_NOW | RTLD_LOCAL))) FAIL("dlopen: %s", dlerror());
    api.token = r->token;
    api.resources = r->uri;
    SYM(instantiate, "fmi3InstantiateCoSimulation") SYM(enter, "fmi3EnterInitializationMode")
    SYM(exit_init, "fmi3ExitInitializationMode") SYM(set_float64, "fmi3SetFloat64") SYM(get_float64, "fmi3GetFloat64")
    SYM(step, "fmi3DoStep") SYM(get_state, "fmi3GetFMUState") SYM(set_state, "fmi3SetFMUState")
    SYM(free_state, "fmi3FreeFMUState") SYM(size, "fmi3SerializedFMUStateSize") SYM(serialize, "fmi3SerializeFMUState")
    SYM(deserialize, "fmi3DeserializeFMUState") SYM(terminate, "fmi3Terminate") SYM(free_instance, "fmi3FreeInstance")
}

static Inst fresh(const Run *r, const char *name) {
    (void)r;
    Inst c = api.instantiate(name, api.token, api.resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                             logger, NULL);
    if (!c) FAIL("fmi3InstantiateCoSimulation returned NULL");
    return c;
}

static Inst started(const Run *r, const char *name) {
    Inst c = fresh(r, name);
    CHECK(api.enter(c, fmi3False, 0.0, r->t0, fmi3False, 0.0));
    CHECK(api.exit_init(c));
    return c;
}

static void set_inputs(Inst c, const unsigned vr[], const double v[], size_t n) {
    CHECK(api.set_float64(c, vr, n, v, n));
}

static void get_outputs(Inst c, const unsigned vr[], double out[], size_t n) {
    CHECK(api.get_float64(c, vr, n, out, n));
}

static void step(Inst c, double t, double h, double *last) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    CHECK(api.step(c, t, h, fmi3True, &event, &terminate, &early, last));
    if (event || terminate || early) FAIL("fmi3DoStep: flags %d %d %d", event, terminate, early);
}

static void print_last(Inst c, double last) {
    (void)c;
    if (isnan(last)) printf("-");
    else printf("%a", last);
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
    fmi3Byte *bytes = malloc(n ? n : 1);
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
    fmi3Byte *bytes = malloc(n > 0 ? (size_t)n : 1);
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
