/* BadGuid2: an FMI 2.0 instantiation that fails (see modelDescription.xml).
 *
 *   t = time
 *
 * Its modelDescription.xml's guid is not the binary's (as after an edited model
 * description): fmi2Instantiate logs "wrong guid" and returns NULL.
 */
#define MODEL_NAME "BadGuid2"
#define MODEL_GUID "{7b9d1f3c-5e7a-4b2d-9f4c-6e8a0b2d4f68}"

enum { T, NVARS };

typedef struct {
    int unused;
} ModelState;

#include "../fmu_common.h"


static const VarInfo VARS[NVARS] = {
    [T] = {"t", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) { (void)inst; }

static void model_calculate(Instance *inst) { inst->r[T] = inst->time; }

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    (void)inst, (void)t, (void)h;
    return fmi2OK;
}
