/* NoLoad2: an FMI 2.0 binary that does not load (see modelDescription.xml).
 *
 *   t = adrc_missing_runtime(time)
 *
 * adrc_missing_runtime is defined nowhere: the shared library links (-shared allows
 * undefined symbols) but dlopen refuses it ("undefined symbol: adrc_missing_runtime"), as
 * it refuses an exported FMU whose runtime library is missing on the host.
 */
#define MODEL_NAME "NoLoad2"
#define MODEL_GUID "{6a8c0e2b-4d6f-4a1c-8e3b-5d7f9a1c3e57}"

enum { T, NVARS };

typedef struct {
    int unused;
} ModelState;

#include "../fmu_common.h"

extern double adrc_missing_runtime(double t);

static const VarInfo VARS[NVARS] = {
    [T] = {"t", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) { (void)inst; }

static void model_calculate(Instance *inst) { inst->r[T] = adrc_missing_runtime(inst->time); }

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    (void)inst, (void)t, (void)h;
    return fmi2OK;
}
