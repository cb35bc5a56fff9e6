/* The FMI 2.0 co-simulation API of the test FMUs, on top of one model's variable table.
 *
 * Each FMU is one C file that defines, before including this header,
 *
 *   MODEL_NAME          its model identifier, as a string
 *   MODEL_GUID          the guid of its modelDescription.xml
 *   ModelState          a struct of the model's own state (steps done, flags, ...)
 *   NVARS               the number of variables
 *
 * and, after it, VARS[NVARS], the variable table: the value reference of a variable is its
 * index in VARS (value references are unique over all types),
 *
 * and the three model functions declared below. Everything else (the state
 * machine, checks of value references, types, causality and variability, the status
 * functions, logging, memory) is here, so every test FMU behaves the same way.
 *
 * Behaviour (FMI 2.0, section 4.2.4, "state machine of calling sequence"):
 *  - A call in a state where the standard does not allow it returns fmi2Error and logs
 *    "<function>: illegal call in state <state>"; the state is left as it was.
 *    fmi2FreeInstance is allowed in every state (a master must always be able to clean up),
 *    fmi2Reset in every state but fatal.
 *  - fmi2Set*: fmi2Error for an unknown value reference, a variable of another type (an
 *    Enumeration is set and read with the Integer functions), an output, a fixed parameter
 *    after initialization, or an Integer or Enumeration value out of the variable's range
 *    (min/max; an Enumeration's items). Nothing is set when one of the values is refused.
 *  - fmi2Get*: outputs are computed from the current inputs and parameters at every get
 *    (direct feed-through also in Initialization Mode).
 *  - fmi2DoStep: fmi2Error unless communicationStepSize > 0 and currentCommunicationPoint
 *    is where the last step ended (relative tolerance 1e-9).
 *  - Messages with a status worse than fmi2OK are always passed to the logger; messages
 *    with fmi2OK (category logEvents: instantiated, initialized; nothing per step) only
 *    when logging is on.
 *  - FMU state, directional derivatives, input and output derivatives: unsupported
 *    (fmi2Error, and the capability flags are false).
 */
#ifndef FMU_COMMON_H
#define FMU_COMMON_H

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

typedef enum { TY_REAL, TY_INTEGER, TY_BOOLEAN, TY_STRING, TY_ENUM } VarType;
typedef enum { CA_PARAMETER, CA_INPUT, CA_OUTPUT } Causality;
typedef enum { VA_FIXED, VA_TUNABLE, VA_DISCRETE, VA_CONTINUOUS } Variability;

typedef struct {
    const char *name;
    VarType type;
    Causality causality;
    Variability variability;
    double start_real;     /* start of a Real parameter or input */
    int start_int;         /* start of an Integer, Boolean or Enumeration parameter or input */
    const char *start_str; /* start of a String parameter or input */
    int min, max;          /* Integer or Enumeration: the allowed values when min < max (for an
                              Enumeration its item values, which are consecutive) */
} VarInfo;

/* The model's variable table, defined (with its initializer) after this header; NVARS and
 * ModelState come before it. */
static const VarInfo VARS[NVARS];

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_IN_PROGRESS = 1 << 3,
    ST_STEP_FAILED = 1 << 4,
    ST_STEP_CANCELED = 1 << 5,
    ST_TERMINATED = 1 << 6,
    ST_ERROR = 1 << 7,
    ST_FATAL = 1 << 8
} State;

#define ST_ANY 0x1ff
#define ST_GET (ST_INIT | ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED | ST_TERMINATED | ST_ERROR)
#define ST_SET (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)
#define ST_STATUS (ST_STEP_COMPLETE | ST_STEP_IN_PROGRESS | ST_STEP_FAILED | ST_STEP_CANCELED | ST_TERMINATED | ST_ERROR)

static const char *const CATEGORIES[] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
};
#define NCATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])

typedef struct {
    char *name;
    fmi2CallbackFunctions cb;
    State state;
    int logging_on;
    int category_on[NCATEGORIES];
    double start_time, time, last_successful_time;
    int terminated;
    char pending_message[160];
    fmi2Real r[NVARS];
    fmi2Integer i[NVARS]; /* Integer, Boolean (0/1) and Enumeration values */
    char *s[NVARS];
    ModelState m;
} Instance;

/* ---- provided by the model file ---------------------------------------------------- */

/* Reset the model state (after instantiation and fmi2Reset; start values are set). */
static void model_reset(Instance *inst);
/* Compute the outputs from the current inputs, parameters and state. */
static void model_calculate(Instance *inst);
/* One communication step [t, t + h]. On fmi2OK or fmi2Warning the step is done and time
 * becomes t + h; on fmi2Discard the model sets inst->time, inst->last_successful_time
 * (both t unless it set them) and inst->terminated. */
static fmi2Status model_do_step(Instance *inst, double t, double h);

/* ---- helpers ----------------------------------------------------------------------- */

static const char *state_name(State s) {
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initializationMode";
    case ST_STEP_COMPLETE: return "stepComplete";
    case ST_STEP_IN_PROGRESS: return "stepInProgress";
    case ST_STEP_FAILED: return "stepFailed";
    case ST_STEP_CANCELED: return "stepCanceled";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    case ST_FATAL: return "fatal";
    }
    return "?";
}

static const char *type_name(VarType t) {
    switch (t) {
    case TY_REAL: return "Real";
    case TY_INTEGER: return "Integer";
    case TY_BOOLEAN: return "Boolean";
    case TY_STRING: return "String";
    case TY_ENUM: return "Enumeration";
    }
    return "?";
}

static const char *status_category(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logEvents";
    }
}

/* Log a message. The logger's message is a printf format (FMI 2.0): the text is formatted
 * here and any '%' in it doubled, so a logger that formats and one that does not both
 * show the text. */
static void log_msg(Instance *inst, fmi2Status status, const char *fmt, ...) {
    char text[512], escaped[1024];
    va_list ap;
    size_t j = 0;
    if (inst == NULL || inst->cb.logger == NULL) return;
    if (status == fmi2OK && !(inst->logging_on && inst->category_on[0])) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    for (const char *p = text; *p && j + 2 < sizeof escaped; p++) {
        if (*p == '%') escaped[j++] = '%';
        escaped[j++] = *p;
    }
    escaped[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, status_category(status), escaped);
}

static int allowed(Instance *inst, const char *fn, int states) {
    if (inst == NULL) return 0;
    if (!(inst->state & states)) {
        log_msg(inst, fmi2Error, "%s: illegal call in state %s", fn, state_name(inst->state));
        return 0;
    }
    return 1;
}

static char *copy_string(Instance *inst, const char *s) {
    size_t n = strlen(s) + 1;
    char *p = (char *)inst->cb.allocateMemory(n, 1);
    if (p != NULL) memcpy(p, s, n);
    return p;
}

static void free_strings(Instance *inst) {
    for (size_t k = 0; k < NVARS; k++) {
        if (inst->s[k] != NULL) inst->cb.freeMemory(inst->s[k]);
        inst->s[k] = NULL;
    }
}

/* Start values, model state and time as after fmi2Instantiate. 0 when out of memory. */
static int load_start_values(Instance *inst) {
    free_strings(inst);
    for (size_t k = 0; k < NVARS; k++) {
        const VarInfo *v = &VARS[k];
        if (v->name == NULL) return 0; /* a hole in the model's table */
        inst->r[k] = 0.0;
        inst->i[k] = 0;
        if (v->causality == CA_OUTPUT) continue;
        if (v->type == TY_REAL) inst->r[k] = v->start_real;
        else if (v->type == TY_STRING) {
            inst->s[k] = copy_string(inst, v->start_str);
            if (inst->s[k] == NULL) return 0;
        } else inst->i[k] = v->start_int;
    }
    inst->start_time = inst->time = inst->last_successful_time = 0.0;
    inst->terminated = 0;
    inst->pending_message[0] = '\0';
    memset(&inst->m, 0, sizeof inst->m);
    model_reset(inst);
    return 1;
}

static int same_kind(VarType declared, VarType asked) {
    return declared == asked || (declared == TY_ENUM && asked == TY_INTEGER);
}

/* Can value reference vr be read (get=1) or set (get=0) with the functions of type t now? */
static int check_vr(Instance *inst, const char *fn, fmi2ValueReference vr, VarType t, int get) {
    const VarInfo *v;
    if (vr >= NVARS) {
        log_msg(inst, fmi2Error, "%s: unknown value reference %u", fn, vr);
        return 0;
    }
    v = &VARS[vr];
    if (!same_kind(v->type, t)) {
        log_msg(inst, fmi2Error, "%s: variable %s (value reference %u) is of type %s", fn, v->name, vr,
                type_name(v->type));
        return 0;
    }
    if (get) return 1;
    if (v->causality == CA_OUTPUT) {
        log_msg(inst, fmi2Error, "%s: variable %s (value reference %u) is an output and cannot be set", fn,
                v->name, vr);
        return 0;
    }
    if (v->causality == CA_PARAMETER && v->variability == VA_FIXED && inst->state == ST_STEP_COMPLETE) {
        log_msg(inst, fmi2Error, "%s: variable %s (value reference %u) is a fixed parameter and cannot be set "
                "after initialization", fn, v->name, vr);
        return 0;
    }
    return 1;
}

static int check_array(Instance *inst, const char *fn, size_t nvr, const void *vr, const void *value) {
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        log_msg(inst, fmi2Error, "%s: NULL array for %u values", fn, (unsigned)nvr);
        return 0;
    }
    return 1;
}

#define INST ((Instance *)c)

/* ---- inquire version numbers, logging --------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    int on[NCATEGORIES];
    if (!allowed(INST, "fmi2SetDebugLogging", ST_ANY & ~ST_FATAL)) return fmi2Error;
    for (size_t k = 0; k < NCATEGORIES; k++) on[k] = nCategories == 0;
    if (nCategories > 0 && categories == NULL) {
        log_msg(INST, fmi2Error, "fmi2SetDebugLogging: NULL categories");
        return fmi2Error;
    }
    for (size_t n = 0; n < nCategories; n++) {
        size_t k;
        for (k = 0; k < NCATEGORIES; k++)
            if (categories[n] != NULL && strcmp(categories[n], CATEGORIES[k]) == 0) break;
        if (k == NCATEGORIES) {
            log_msg(INST, fmi2Error, "fmi2SetDebugLogging: unknown log category %s",
                    categories[n] ? categories[n] : "(NULL)");
            return fmi2Error;
        }
        on[k] = 1;
    }
    INST->logging_on = loggingOn ? 1 : 0;
    memcpy(INST->category_on, on, sizeof on);
    return fmi2OK;
}

/* ---- creation and destruction ------------------------------------------------------ */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance tmp, *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    memset(&tmp, 0, sizeof tmp); /* for log_msg before the instance exists */
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_msg(&tmp, fmi2Error, "fmi2Instantiate: wrong guid %s (expected %s)", fmuGUID ? fmuGUID : "(NULL)",
                MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    memset(inst, 0, sizeof *inst);
    inst->cb = *functions;
    inst->name = copy_string(inst, instanceName);
    inst->logging_on = loggingOn ? 1 : 0;
    for (size_t k = 0; k < NCATEGORIES; k++) inst->category_on[k] = 1;
    inst->state = ST_INSTANTIATED;
    if (inst->name == NULL || !load_start_values(inst)) {
        free_strings(inst);
        if (inst->name) functions->freeMemory(inst->name);
        functions->freeMemory(inst);
        return NULL;
    }
    log_msg(inst, fmi2OK, "fmi2Instantiate: instance %s of " MODEL_NAME, instanceName);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = INST;
    if (inst == NULL) return;
    free_strings(inst);
    if (inst->name) inst->cb.freeMemory(inst->name);
    inst->cb.freeMemory(inst);
}

/* ---- initialization, termination, reset -------------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!allowed(INST, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    INST->start_time = INST->time = INST->last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!allowed(INST, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    INST->state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!allowed(INST, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    INST->state = ST_STEP_COMPLETE;
    model_calculate(INST);
    log_msg(INST, fmi2OK, "fmi2ExitInitializationMode: initialized at t=%.17g", INST->time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!allowed(INST, "fmi2Terminate", ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED)) return fmi2Error;
    INST->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!allowed(INST, "fmi2Reset", ST_ANY & ~ST_FATAL)) return fmi2Error;
    if (!load_start_values(INST)) {
        log_msg(INST, fmi2Fatal, "fmi2Reset: out of memory");
        INST->state = ST_FATAL;
        return fmi2Fatal;
    }
    INST->state = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---- getting and setting values ---------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    if (!allowed(INST, "fmi2GetReal", ST_GET) || !check_array(INST, "fmi2GetReal", nvr, vr, value)) return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2GetReal", vr[n], TY_REAL, 1)) return fmi2Error;
    model_calculate(INST);
    for (size_t n = 0; n < nvr; n++) value[n] = INST->r[vr[n]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    if (!allowed(INST, "fmi2GetInteger", ST_GET) || !check_array(INST, "fmi2GetInteger", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2GetInteger", vr[n], TY_INTEGER, 1)) return fmi2Error;
    model_calculate(INST);
    for (size_t n = 0; n < nvr; n++) value[n] = INST->i[vr[n]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    if (!allowed(INST, "fmi2GetBoolean", ST_GET) || !check_array(INST, "fmi2GetBoolean", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2GetBoolean", vr[n], TY_BOOLEAN, 1)) return fmi2Error;
    model_calculate(INST);
    for (size_t n = 0; n < nvr; n++) value[n] = INST->i[vr[n]] ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    if (!allowed(INST, "fmi2GetString", ST_GET) || !check_array(INST, "fmi2GetString", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2GetString", vr[n], TY_STRING, 1)) return fmi2Error;
    model_calculate(INST);
    for (size_t n = 0; n < nvr; n++) value[n] = INST->s[vr[n]] ? INST->s[vr[n]] : "";
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    if (!allowed(INST, "fmi2SetReal", ST_SET) || !check_array(INST, "fmi2SetReal", nvr, vr, value)) return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2SetReal", vr[n], TY_REAL, 0)) return fmi2Error;
    for (size_t n = 0; n < nvr; n++) INST->r[vr[n]] = value[n];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    if (!allowed(INST, "fmi2SetInteger", ST_SET) || !check_array(INST, "fmi2SetInteger", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++) {
        const VarInfo *v;
        if (!check_vr(INST, "fmi2SetInteger", vr[n], TY_INTEGER, 0)) return fmi2Error;
        v = &VARS[vr[n]];
        if (v->min < v->max && (value[n] < v->min || value[n] > v->max)) {
            log_msg(INST, fmi2Error, "fmi2SetInteger: %d is not allowed for %s variable %s (value reference %u): "
                    "%d to %d", value[n], type_name(v->type), v->name, vr[n], v->min, v->max);
            return fmi2Error;
        }
    }
    for (size_t n = 0; n < nvr; n++) INST->i[vr[n]] = value[n];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    if (!allowed(INST, "fmi2SetBoolean", ST_SET) || !check_array(INST, "fmi2SetBoolean", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++)
        if (!check_vr(INST, "fmi2SetBoolean", vr[n], TY_BOOLEAN, 0)) return fmi2Error;
    for (size_t n = 0; n < nvr; n++) INST->i[vr[n]] = value[n] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    if (!allowed(INST, "fmi2SetString", ST_SET) || !check_array(INST, "fmi2SetString", nvr, vr, value))
        return fmi2Error;
    for (size_t n = 0; n < nvr; n++) {
        if (!check_vr(INST, "fmi2SetString", vr[n], TY_STRING, 0)) return fmi2Error;
        if (value[n] == NULL) {
            log_msg(INST, fmi2Error, "fmi2SetString: NULL string for %s", VARS[vr[n]].name);
            return fmi2Error;
        }
    }
    for (size_t n = 0; n < nvr; n++) {
        char *p = copy_string(INST, value[n]);
        if (p == NULL) {
            log_msg(INST, fmi2Error, "fmi2SetString: out of memory");
            return fmi2Error;
        }
        if (INST->s[vr[n]] != NULL) INST->cb.freeMemory(INST->s[vr[n]]);
        INST->s[vr[n]] = p;
    }
    return fmi2OK;
}

/* ---- unsupported: FMU state, derivatives -------------------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    if (INST != NULL) log_msg(INST, fmi2Error, "%s: not supported by " MODEL_NAME, fn);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* ---- stepping ------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = INST;
    double t = currentCommunicationPoint, h = communicationStepSize;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(inst, "fmi2DoStep", ST_STEP_COMPLETE)) return fmi2Error;
    if (!(h > 0.0)) {
        log_msg(inst, fmi2Error, "fmi2DoStep: communicationStepSize %.17g is not > 0", h);
        return fmi2Error;
    }
    if (!(fabs(t - inst->time) <= 1e-9 * fmax(1.0, fabs(inst->time)))) {
        log_msg(inst, fmi2Error, "fmi2DoStep: currentCommunicationPoint %.17g is not where the last step ended "
                "(%.17g)", t, inst->time);
        return fmi2Error;
    }
    inst->time = inst->last_successful_time = t;
    status = model_do_step(inst, t, h);
    switch (status) {
    case fmi2OK:
    case fmi2Warning:
        inst->time = inst->last_successful_time = t + h;
        break;
    case fmi2Discard:
        inst->state = ST_STEP_FAILED;
        break;
    case fmi2Error:
        inst->state = ST_ERROR;
        break;
    case fmi2Fatal:
        inst->state = ST_FATAL;
        break;
    case fmi2Pending:
        inst->state = ST_STEP_IN_PROGRESS;
        break;
    }
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (!allowed(INST, "fmi2CancelStep", ST_STEP_IN_PROGRESS)) return fmi2Error;
    INST->state = ST_STEP_CANCELED;
    return fmi2OK;
}

/* ---- status ----------------------------------------------------------------------------- */

static fmi2Status no_status(Instance *inst, const char *fn, fmi2StatusKind s) {
    log_msg(inst, fmi2Discard, "%s: status kind %d is not available", fn, (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    if (!allowed(INST, "fmi2GetStatus", ST_STATUS) || value == NULL) return fmi2Error;
    if (s == fmi2DoStepStatus && INST->state == ST_STEP_IN_PROGRESS) {
        *value = fmi2Pending; /* the asynchronous step never finishes */
        return fmi2OK;
    }
    return no_status(INST, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (!allowed(INST, "fmi2GetRealStatus", ST_STATUS) || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = INST->last_successful_time;
        return fmi2OK;
    }
    return no_status(INST, "fmi2GetRealStatus", s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    if (!allowed(INST, "fmi2GetIntegerStatus", ST_STATUS) || value == NULL) return fmi2Error;
    return no_status(INST, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!allowed(INST, "fmi2GetBooleanStatus", ST_STATUS) || value == NULL) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = INST->terminated ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return no_status(INST, "fmi2GetBooleanStatus", s);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    if (!allowed(INST, "fmi2GetStringStatus", ST_STATUS) || value == NULL) return fmi2Error;
    if (s == fmi2PendingStatus && INST->state == ST_STEP_IN_PROGRESS) {
        *value = INST->pending_message;
        return fmi2OK;
    }
    return no_status(INST, "fmi2GetStringStatus", s);
}

#undef INST

#endif
