/* Warner3: one step returns fmi3Warning (see ../README.md).
 *
 *   y     = 2 u               Float64, 1
 *   steps = steps done        Int32
 *
 * The step that makes steps = warn_at returns fmi3Warning and logs
 * "Warner3: step <n> is only approximate" (a warning: the run goes on).
 */
#define MODEL_NAME "Warner3"
#define MODEL_TOKEN "{5d7c3b1a-2e4f-4a6b-8c9d-0e1f2a3b4c5d}"
#define NVARS 5
#define NF64 3
#define NI32 2
#define NI64 0
#define NBOOL 0
#define NSTR 0

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"warn_at", TY_INT32, CA_PARAMETER, 0, 0, 1},
    {"u", TY_FLOAT64, CA_INPUT, 0, 1, 1},
    {"y", TY_FLOAT64, CA_OUTPUT, 0, 2, 1},
    {"steps", TY_INT32, CA_OUTPUT, 0, 1, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0, 1.0};
static const fmi3Int32 I32_START[NI32 + 1] = {2};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->time;
    m->f64[2] = 2.0 * m->f64[1];
    m->i32[1] = (fmi3Int32)m->steps;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)terminate;
    if (m->steps == m->i32[0]) {
        logf3(m, fmi3Warning, "Warner3: step %ld is only approximate", m->steps);
        return fmi3Warning;
    }
    return fmi3OK;
}
