/* Feedthrough: y = u, direct feed-through (see modelDescription.xml). Two of them wired in
 * a ring make an algebraic loop; a chain of them has an initialisation order. */
#define MODEL_NAME "Feedthrough"
#define MODEL_GUID "{4826db07-267f-4784-9969-e6135f419051}"

enum { U, Y, NVARS };

typedef struct {
    int unused;
} ModelState;

#include "../fmu_common.h"

static const VarInfo VARS[NVARS] = {
    [U] = {"u", TY_REAL, CA_INPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
    [Y] = {"y", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) { (void)inst; }

static void model_calculate(Instance *inst) { inst->r[Y] = inst->r[U]; }

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    (void)inst;
    (void)t;
    (void)h;
    return fmi2OK;
}
