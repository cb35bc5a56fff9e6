/* Sized3: an input array whose size is a structural parameter (see ../README.md).
 *
 *   total = w[1] + ... + w[n]   Float64, 1
 *
 * n (UInt64, structuralParameter, start 2) is not settable here (the FMU offers no
 * Configuration Mode): w always has 2 elements. The master refuses the FMU at load.
 */
#define MODEL_NAME "Sized3"
#define MODEL_TOKEN "{9b2d4f6a-8c0e-4a1b-9d3f-5e7a9c1b3d5f}"
#define NVARS 4
#define NF64 4
#define NI32 0
#define NI64 0
#define NBOOL 0
#define NSTR 0

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"n", TY_OTHER, CA_STRUCTURAL, 0, 0, 1},
    {"w", TY_FLOAT64, CA_INPUT, 0, 1, 2},
    {"total", TY_FLOAT64, CA_OUTPUT, 0, 3, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0, 1.0, 2.0};
static const fmi3Int32 I32_START[NI32 + 1] = {0};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};

static void model_outputs(Instance *m) {
    m->f64[0] = m->time;
    m->f64[3] = m->f64[1] + m->f64[2];
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
