/* Clocks3: Scheduled Execution only, with a Clock (see ../README.md).
 *
 *   count = ticks of the clock tick   Int32
 *
 * Its model description offers ScheduledExecution and no CoSimulation: the master refuses it
 * when the scenario is loaded, naming Scheduled Execution and the Clock. The binary answers
 * every call with fmi3Error (fmi3InstantiateScheduledExecution: "scheduled execution is not
 * supported", fmu3_common.h): it is never instantiated.
 */
#define MODEL_NAME "Clocks3"
#define MODEL_TOKEN "{1d3f5b7a-9c2e-4a6b-8d0f-3e5a7c9b1d24}"
#define NVARS 3
#define NF64 1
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
    {"tick", TY_OTHER, CA_INPUT, 0, 0, 1},
    {"count", TY_INT32, CA_OUTPUT, 0, 0, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0};
static const fmi3Int32 I32_START[NI32 + 1] = {0};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->time;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
