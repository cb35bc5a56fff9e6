/* Faulty: y = u until a fault of kind fail_kind at fail_at (see modelDescription.xml).
 *
 * The fault is in the first step that would end after fail_at (by more than 1e-9
 * relative): for fail_at = 0.5 and steps of 0.1, the step from 0.5 to 0.6.
 *
 *   fail_kind 0  no fault
 *             1  fmi2DoStep returns fmi2Discard, not terminated (fmi2Terminated: false,
 *                fmi2LastSuccessfulTime: the step's start); state stepFailed
 *             2  fmi2DoStep returns fmi2Error; state error
 *             3  fmi2DoStep returns fmi2Fatal; state fatal
 *             4  the step is done (fmi2OK) and y is NaN from then on
 *             5  that step returns fmi2Warning (once) and is done; y = u all along
 *             6  fmi2DoStep returns fmi2Pending, although canRunAsynchronuously is false: the
 *                step never finishes (fmi2GetStatus(fmi2DoStepStatus) gives fmi2Pending,
 *                fmi2GetStringStatus(fmi2PendingStatus) says so; fmi2CancelStep cancels it)
 *
 * Each fault is logged, naming the kind, the step and fail_at (kind 4 with status fmi2OK,
 * so only with logging on).
 */
#define MODEL_NAME "Faulty"
#define MODEL_GUID "{7d85a064-f4bf-4efe-8a3c-0cfb4d427930}"

enum { FAIL_AT, FAIL_KIND, U, Y, NVARS };

typedef struct {
    int nan_active;
    int warned;
} ModelState;

#include "../fmu_common.h"

static const VarInfo VARS[NVARS] = {
    [FAIL_AT] = {"fail_at", TY_REAL, CA_PARAMETER, VA_FIXED, 0.5, 0, NULL, 0, 0},
    [FAIL_KIND] = {"fail_kind", TY_INTEGER, CA_PARAMETER, VA_FIXED, 0.0, 0, NULL, 0, 6},
    [U] = {"u", TY_REAL, CA_INPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
    [Y] = {"y", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) {
    inst->m.nan_active = 0;
    inst->m.warned = 0;
}

static void model_calculate(Instance *inst) { inst->r[Y] = inst->m.nan_active ? NAN : inst->r[U]; }

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    double fail_at = inst->r[FAIL_AT];
    int kind = inst->i[FAIL_KIND];
    if (kind == 0 || !(t + h > fail_at + 1e-9 * fmax(1.0, fabs(fail_at)))) return fmi2OK;
    switch (kind) {
    case 1:
        log_msg(inst, fmi2Discard, "fail_kind 1: fmi2DoStep from t=%.17g to %.17g (fail_at %.17g) returns "
                "fmi2Discard, not terminated", t, t + h, fail_at);
        return fmi2Discard;
    case 2:
        log_msg(inst, fmi2Error, "fail_kind 2: fmi2DoStep from t=%.17g to %.17g (fail_at %.17g) returns fmi2Error",
                t, t + h, fail_at);
        return fmi2Error;
    case 3:
        log_msg(inst, fmi2Fatal, "fail_kind 3: fmi2DoStep from t=%.17g to %.17g (fail_at %.17g) returns fmi2Fatal",
                t, t + h, fail_at);
        return fmi2Fatal;
    case 4:
        if (!inst->m.nan_active)
            log_msg(inst, fmi2OK, "fail_kind 4: output y is NaN from t=%.17g on (fail_at %.17g)", t + h, fail_at);
        inst->m.nan_active = 1;
        return fmi2OK;
    case 5:
        if (inst->m.warned) return fmi2OK;
        inst->m.warned = 1;
        log_msg(inst, fmi2Warning, "fail_kind 5: fmi2DoStep from t=%.17g to %.17g (fail_at %.17g) returns "
                "fmi2Warning; the step is done", t, t + h, fail_at);
        return fmi2Warning;
    default: /* 6 */
        snprintf(inst->pending_message, sizeof inst->pending_message,
                 "fail_kind 6: the step from t=%.17g to %.17g is pending and never finishes", t, t + h);
        log_msg(inst, fmi2Pending, "fail_kind 6: fmi2DoStep from t=%.17g to %.17g (fail_at %.17g) returns "
                "fmi2Pending (asynchronous, never finishes)", t, t + h, fail_at);
        return fmi2Pending;
    }
}
