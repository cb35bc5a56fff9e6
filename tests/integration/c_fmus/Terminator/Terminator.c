/* Terminator: x = time; asks to stop at t_end (see modelDescription.xml).
 *
 * A step that would end after t_end (by more than 1e-9 relative) is done only up to
 * t_end: fmi2DoStep returns fmi2Discard, fmi2GetBooleanStatus(fmi2Terminated) then gives
 * fmi2True and fmi2GetRealStatus(fmi2LastSuccessfulTime) gives t_end, and x = t_end.
 * The instance is then in state stepFailed (fmi2Terminate, fmi2Get*, fmi2Reset,
 * fmi2FreeInstance; a further fmi2DoStep is an error).
 */
#define MODEL_NAME "Terminator"
#define MODEL_GUID "{6ee0fb8f-c1a7-4724-9f76-2c2c4ebadedb}"

enum { T_END, X, NVARS };

typedef struct {
    int unused;
} ModelState;

#include "../fmu_common.h"

static const VarInfo VARS[NVARS] = {
    [T_END] = {"t_end", TY_REAL, CA_PARAMETER, VA_FIXED, 0.55, 0, NULL, 0, 0},
    [X] = {"x", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) { (void)inst; }

static void model_calculate(Instance *inst) { inst->r[X] = inst->time; }

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    double t_end = inst->r[T_END];
    if (t + h > t_end + 1e-9 * fmax(1.0, fabs(t_end))) {
        double reached = t_end > t ? t_end : t;
        inst->time = inst->last_successful_time = reached;
        inst->terminated = 1;
        log_msg(inst, fmi2Discard, "fmi2DoStep from t=%.17g to %.17g: stopped at t_end=%.17g, the simulation "
                "is terminated", t, t + h, reached);
        return fmi2Discard;
    }
    return fmi2OK;
}
