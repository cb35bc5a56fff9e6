/* Arrays3: arrays of every type the master exchanges, through (see ../README.md).
 *
 *   y[i]     = k[i] * u[i] + v * t             Float64[3], m
 *   total    = y[1] + y[2] + y[3]              Float64, m
 *   m[i,j]   = n[j,i] + shift                  Int32[2,2] (the transpose of n, shifted)
 *   steps    = steps done since initialisation Int32
 *   e_out[i] = e[3 - i]                        Enumeration (Int64) [2], reversed
 *   c[i]     = not b[4 - i]                    Boolean[3], reversed and negated
 *   r[i]     = s[3 - i] + suffix               String[2], reversed, suffix appended
 *
 * t is the FMU's time: the start time in Initialization Mode, the end of the last step after it.
 */
#define MODEL_NAME "Arrays3"
#define MODEL_TOKEN "{8c4e810f-3df3-4a00-8276-176fa3c9ca03}"
#define NVARS 17
#define NF64 12
#define NI32 10
#define NI64 4
#define NBOOL 6
#define NSTR 5

typedef struct {
    char buf[2][256]; /* the r values being built */
} ModelState;

#include "../fmu3_common.h"

enum { K = 1, U = 4, V = 7, Y = 8, TOTAL = 11 };          /* Float64 storage */
enum { SHIFT = 0, N = 1, M = 5, STEPS = 9 };             /* Int32 storage */
enum { E = 0, E_OUT = 2 };                               /* Int64 storage */
enum { B = 0, C = 3 };                                   /* Boolean storage */
enum { SUFFIX = 0, S = 1, R = 3 };                       /* String storage */

static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"k", TY_FLOAT64, CA_PARAMETER, 1, K, 3},
    {"u", TY_FLOAT64, CA_INPUT, 0, U, 3},
    {"v", TY_FLOAT64, CA_INPUT, 0, V, 1},
    {"y", TY_FLOAT64, CA_OUTPUT, 0, Y, 3},
    {"total", TY_FLOAT64, CA_OUTPUT, 0, TOTAL, 1},
    {"shift", TY_INT32, CA_PARAMETER, 1, SHIFT, 1},
    {"n", TY_INT32, CA_INPUT, 0, N, 4},
    {"m", TY_INT32, CA_OUTPUT, 0, M, 4},
    {"steps", TY_INT32, CA_OUTPUT, 0, STEPS, 1},
    {"e", TY_INT64, CA_INPUT, 0, E, 2},
    {"e_out", TY_INT64, CA_OUTPUT, 0, E_OUT, 2},
    {"b", TY_BOOLEAN, CA_INPUT, 0, B, 3},
    {"c", TY_BOOLEAN, CA_OUTPUT, 0, C, 3},
    {"suffix", TY_STRING, CA_PARAMETER, 1, SUFFIX, 1},
    {"s", TY_STRING, CA_INPUT, 0, S, 2},
    {"r", TY_STRING, CA_OUTPUT, 0, R, 2},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0, 1.0, 2.0, 3.0, 0.5, 1.5, 2.5, 0.0};
static const fmi3Int32 I32_START[NI32 + 1] = {10, 1, 2, 3, 4};
static const fmi3Int64 I64_START[NI64 + 1] = {1, 3};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false, true, true};
static const char *const STR_START[NSTR + 1] = {"!", "a", "b", "", ""};

static void model_outputs(Instance *m) {
    double *f = m->f64;
    int i, j;
    f[0] = m->time;
    f[TOTAL] = 0.0;
    for (i = 0; i < 3; i++) {
        f[Y + i] = f[K + i] * f[U + i] + f[V] * m->time;
        f[TOTAL] += f[Y + i];
    }
    for (i = 0; i < 2; i++)
        for (j = 0; j < 2; j++)
            m->i32[M + 2 * i + j] = m->i32[N + 2 * j + i] + m->i32[SHIFT];
    m->i32[STEPS] = (fmi3Int32)m->steps;
    for (i = 0; i < 2; i++)
        m->i64[E_OUT + i] = m->i64[E + 1 - i];
    for (i = 0; i < 3; i++)
        m->b[C + i] = !m->b[B + 2 - i];
    for (i = 0; i < 2; i++) {
        snprintf(m->model.buf[i], sizeof m->model.buf[i], "%s%s", m->str[S + 1 - i], m->str[SUFFIX]);
        set_string(m, R + i, m->model.buf[i]);
    }
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
