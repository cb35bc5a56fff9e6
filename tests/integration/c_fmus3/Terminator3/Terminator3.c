/* Terminator3: ends the simulation itself (see ../README.md).
 *
 *   x     = t                 Float64, s (the FMU's time)
 *   steps = steps done        Int32
 *
 * The step that makes steps = stop_after returns fmi3OK with terminateSimulation = true
 * (logged: "Terminator3: stop_after = <n> steps reached").
 */
#define MODEL_NAME "Terminator3"
#define MODEL_TOKEN "{0f9a6f2e-54b1-4c4c-9d0e-3b8f2a7c1d11}"
#define NVARS 4
#define NF64 2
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
    {"stop_after", TY_INT32, CA_PARAMETER, 0, 0, 1},
    {"x", TY_FLOAT64, CA_OUTPUT, 0, 1, 1},
    {"steps", TY_INT32, CA_OUTPUT, 0, 1, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0};
static const fmi3Int32 I32_START[NI32 + 1] = {3};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->f64[1] = m->time;
    m->i32[1] = (fmi3Int32)m->steps;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    if (m->steps >= m->i32[0]) {
        *terminate = fmi3True;
        logf3(m, fmi3OK, "Terminator3: stop_after = %d steps reached", (int)m->i32[0]);
    }
    return fmi3OK;
}
