/* Structural3: an output array whose size is a UInt64 structural parameter that Configuration
 * Mode may set (see ../README.md).
 *
 *   y[i]  = gain * i + u * t     Float64 [n], i = 1 .. n
 *   total = y[1] + ... + y[n]    Float64
 *
 * n (start 3) may be set to 1 .. 6 in Configuration Mode (fmu3_common.h refuses more).
 */
#define MODEL_NAME "Structural3"
#define MODEL_TOKEN "{5a7c9e1b-3d5f-4b6a-8c0e-2f4a6b8d0c1e}"
#define NVARS 6
#define NF64 10
#define NI32 0
#define NI64 0
#define NBOOL 0
#define NSTR 0
#define NU64 1
#define MAX_N 6

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

enum { F_TIME, F_GAIN, F_U, F_Y, F_TOTAL = F_Y + MAX_N };

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, F_TIME, 1},
    {"n", TY_UINT64, CA_STRUCTURAL, 0, 0, 1},
    {"gain", TY_FLOAT64, CA_PARAMETER, 1, F_GAIN, 1},
    {"u", TY_FLOAT64, CA_INPUT, 0, F_U, 1},
    {"y", TY_FLOAT64, CA_OUTPUT, 0, F_Y, MAX_N, 1},
    {"total", TY_FLOAT64, CA_OUTPUT, 0, F_TOTAL, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {[F_GAIN] = 2.0, [F_U] = 0.5};
static const fmi3Int32 I32_START[NI32 + 1] = {0};
static const fmi3Int64 I64_START[NI64 + 1] = {0};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};
static const fmi3UInt64 U64_START[NU64 + 1] = {3};

static void model_outputs(Instance *m) {
    size_t i, n = (size_t)m->u64[0];
    double total = 0.0;
    m->f64[F_TIME] = m->time;
    for (i = 0; i < n; i++) {
        m->f64[F_Y + i] = m->f64[F_GAIN] * (double)(i + 1) + m->f64[F_U] * m->time;
        total += m->f64[F_Y + i];
    }
    m->f64[F_TOTAL] = total;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
