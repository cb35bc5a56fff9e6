/* BadToken3: an instantiation that fails (see ../README.md).
 *
 *   x = t   Float64, s
 *
 * Its modelDescription.xml's instantiationToken is not the binary's (as after an edited
 * model description): fmi3InstantiateCoSimulation logs "wrong instantiationToken" and
 * returns NULL.
 */
#define MODEL_NAME "BadToken3"
#define MODEL_TOKEN "{4f6b8d0a-2c4e-4d5f-8a1b-9c3e5f7a9b46}"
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
    m->f64[1] = m->time;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
