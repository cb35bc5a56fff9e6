/* EarlyStop3: ends the simulation inside a step (see ../README.md).
 *
 *   x     = t                 Float64, s (the FMU's time)
 *   steps = steps done        Int32
 *
 * The step that would pass stop_at ends at stop_at instead: fmi3OK with
 * terminateSimulation = true and lastSuccessfulTime = stop_at (logged
 * "EarlyStop3: stopped at t = <stop_at>"); its outputs are those at stop_at.
 */
#define MODEL_NAME "EarlyStop3"
#define MODEL_TOKEN "{7e2b4d6f-1a3c-4e5b-9f7a-0c2e4a6b8d13}"
#define NVARS 4
#define NF64 3
#define NI32 1
#define NI64 0
#define NBOOL 0
#define NSTR 0

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"stop_at", TY_FLOAT64, CA_PARAMETER, 0, 1, 1},
    {"x", TY_FLOAT64, CA_OUTPUT, 0, 2, 1},
    {"steps", TY_INT32, CA_OUTPUT, 0, 0, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0, 0.25};
static const fmi3Int32 I32_START[NI32 + 1] = {0};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->f64[2] = m->time;
    m->i32[0] = (fmi3Int32)m->steps;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    if (m->time >= m->f64[1]) {
        m->time = m->f64[1];
        *terminate = fmi3True;
        logf3(m, fmi3OK, "EarlyStop3: stopped at t = %g", m->time);
    }
    return fmi3OK;
}
