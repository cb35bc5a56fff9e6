/* NoLoad3: a binary that does not load (see ../README.md).
 *
 *   x = adrc_missing_runtime(t)   Float64, s
 *
 * adrc_missing_runtime is defined nowhere: the shared library links (-shared allows
 * undefined symbols) but dlopen refuses it ("undefined symbol: adrc_missing_runtime"), as
 * it refuses an exported FMU whose runtime library is missing on the host.
 */
#define MODEL_NAME "NoLoad3"
#define MODEL_TOKEN "{2e4a6c8b-0d1f-4b3a-9c5e-7f1a3b5d7e35}"
#define NVARS 2
#define NF64 2
#define NI32 0
#define NI64 0
#define NBOOL 0
#define NSTR 0

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

extern double adrc_missing_runtime(double t);

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"x", TY_FLOAT64, CA_OUTPUT, 0, 1, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0};
static const fmi3Int32 I32_START[NI32 + 1] = {0};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->time;
    m->f64[1] = adrc_missing_runtime(m->time);
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
