/* Counter: no inputs; counts its steps (see modelDescription.xml).
 *
 *   n    = start_n + steps done        (wraps at INT_MAX)
 *   even = n is even
 *   t    = the communication point reached by the last step (the start time before any)
 */
#define MODEL_NAME "Counter"
#define MODEL_GUID "{973edf6f-d5fc-40ec-9e8e-ad3dd0c5e83c}"

enum { START_N, N, EVEN, T, NVARS };

typedef struct {
    int steps;
} ModelState;

#include "../fmu_common.h"

static const VarInfo VARS[NVARS] = {
    [START_N] = {"start_n", TY_INTEGER, CA_PARAMETER, VA_FIXED, 0.0, 0, NULL, 0, 0},
    [N] = {"n", TY_INTEGER, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [EVEN] = {"even", TY_BOOLEAN, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [T] = {"t", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) { inst->m.steps = 0; }

static void model_calculate(Instance *inst) {
    int n = (int)((unsigned)inst->i[START_N] + (unsigned)inst->m.steps);
    inst->i[N] = n;
    inst->i[EVEN] = n % 2 == 0;
    inst->r[T] = inst->time;
}

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    (void)t;
    (void)h;
    inst->m.steps++;
    return fmi2OK;
}
