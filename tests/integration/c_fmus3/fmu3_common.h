/* The FMI 3.0 co-simulation API of the FMI 3.0 test FMUs, on top of one model's variable table.
 *
 * Each FMU is one C file that defines, before including this header,
 *
 *   MODEL_NAME     its model identifier, as a string
 *   MODEL_TOKEN    the instantiationToken of its modelDescription.xml
 *   NVARS          the number of variables (value references 0 .. NVARS-1)
 *   NF64 NI32 NI64 NBOOL NSTR   how many Float64, Int32, Int64 (Enumeration), Boolean and
 *                  String values all its variables hold together (an array counts its size)
 *   NF32 NI8 NU8 NI16 NU16 NU32 NU64 NBIN   likewise for Float32, Int8, UInt8, Int16, UInt16,
 *                  UInt32, UInt64 and Binary (optional: 0 when not defined)
 *   ModelState     a struct of the model's own state (may be empty but for a dummy field)
 *
 * and, after it, the tables
 *
 *   VARS[NVARS]    the variables: the value reference of a variable is its index in VARS;
 *                  ``offset`` is where its values start in the instance's storage of its
 *                  type, ``size`` how many it holds (1 for a scalar, the product of the
 *                  dimensions for an array, row-major as FMI 3.0 serialises arrays)
 *                  ``sized_by`` (optional, 0 = a fixed size) is the value reference of the
 *                  UInt64 structural parameter whose value is the array's size; ``size``
 *                  is then the largest size it may take (the storage kept for it)
 *   F64_START, I32_START, I64_START, BOOL_START, STR_START   the start values (and, for
 *                  the optional types, F32_START ... U64_START; BIN_START as hex texts,
 *                  "0a1b" for the two bytes 0x0a 0x1b; a table left undefined is all 0)
 *
 * and the two model functions declared below. Everything else (the state machine, the checks
 * of value references, types, causality, variability and value counts, logging, memory) is
 * here, so every FMI 3.0 test FMU behaves the same way.
 *
 * Behaviour (FMI 3.0, section 4.2 "state machine of the co-simulation interface", reduced to
 * what a co-simulation master without event mode uses):
 *  - A call in a state where it is not allowed returns fmi3Error and logs
 *    "<function>: illegal call in state <state>".
 *  - fmi3Get/Set<Type>: one value reference stands for all values of its array; fmi3Error for
 *    an unknown value reference, a variable of another type, nValues other than the sum of
 *    the sizes, setting an output, a fixed parameter after initialisation, or the
 *    independent variable. Nothing is set when the call is refused. fmi3GetString and
 *    fmi3GetBinary return the FMU's own memory, valid until its next call; fmi3SetString
 *    and fmi3SetBinary copy (a Binary value of at most MAX_BINARY bytes).
 *  - Configuration Mode (fmi3EnterConfigurationMode from Instantiated, fmi3Exit... back):
 *    a structural parameter is set there only; a UInt64 one that sizes arrays must lie in
 *    1 .. the smallest of their largest sizes. An array sized by it holds as many values as
 *    its current value (the first of its start values).
 *  - Outputs are computed from the current inputs, parameters and time at every get (direct
 *    feed-through, also in Initialization Mode).
 *  - fmi3DoStep: fmi3Error unless communicationStepSize > 0 and currentCommunicationPoint is
 *    where the last step ended (relative tolerance 1e-9); it advances the time, then calls
 *    model_step, which may end the simulation (terminateSimulation) or return fmi3Warning.
 *  - Messages worse than fmi3OK are always logged; fmi3OK ones only when logging is on.
 *  - Every other FMI 3.0 function: fmi3Error, "not supported" (fmu3_unsupported.h).
 */
#ifndef FMU3_COMMON_H
#define FMU3_COMMON_H

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#ifndef NF32
#define NF32 0
#endif
#ifndef NI8
#define NI8 0
#endif
#ifndef NU8
#define NU8 0
#endif
#ifndef NI16
#define NI16 0
#endif
#ifndef NU16
#define NU16 0
#endif
#ifndef NU32
#define NU32 0
#endif
#ifndef NU64
#define NU64 0
#endif
#ifndef NBIN
#define NBIN 0
#endif
/* the largest Binary value an FMU keeps, bytes */
#define MAX_BINARY 64

typedef enum { TY_FLOAT64, TY_INT32, TY_INT64, TY_BOOLEAN, TY_STRING, TY_OTHER, TY_FLOAT32, TY_INT8,
               TY_UINT8, TY_INT16, TY_UINT16, TY_UINT32, TY_UINT64, TY_BINARY } VarType;
typedef enum { CA_INDEPENDENT, CA_STRUCTURAL, CA_PARAMETER, CA_INPUT, CA_OUTPUT } Causality;

typedef struct {
    const char *name;
    VarType type;
    Causality causality;
    int tunable;   /* a parameter that may be set after initialisation */
    size_t offset; /* first value in the storage of its type */
    size_t size;   /* number of values (an array's size; its largest when sized_by) */
    fmi3ValueReference sized_by; /* the UInt64 structural parameter that is its size, or 0 */
} VarInfo;

static const VarInfo VARS[NVARS];
static const fmi3Float64 F64_START[NF64 + 1];
static const fmi3Int32 I32_START[NI32 + 1];
static const fmi3Int64 I64_START[NI64 + 1];
static const fmi3Boolean BOOL_START[NBOOL + 1];
static const char *const STR_START[NSTR + 1];
static const fmi3Float32 F32_START[NF32 + 1];
static const fmi3Int8 I8_START[NI8 + 1];
static const fmi3UInt8 U8_START[NU8 + 1];
static const fmi3Int16 I16_START[NI16 + 1];
static const fmi3UInt16 U16_START[NU16 + 1];
static const fmi3UInt32 U32_START[NU32 + 1];
static const fmi3UInt64 U64_START[NU64 + 1];
static const char *const BIN_START[NBIN + 1];

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4,
    ST_CONFIG = 1 << 5
} State;

typedef struct {
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    bool logging;
    State state;
    fmi3Float64 start, time;
    long steps;
    fmi3Float64 f64[NF64 + 1];
    fmi3Int32 i32[NI32 + 1];
    fmi3Int64 i64[NI64 + 1];
    fmi3Boolean b[NBOOL + 1];
    char *str[NSTR + 1];
    fmi3Float32 f32[NF32 + 1];
    fmi3Int8 i8[NI8 + 1];
    fmi3UInt8 u8[NU8 + 1];
    fmi3Int16 i16[NI16 + 1];
    fmi3UInt16 u16[NU16 + 1];
    fmi3UInt32 u32[NU32 + 1];
    fmi3UInt64 u64[NU64 + 1];
    fmi3Byte bin[NBIN + 1][MAX_BINARY];
    size_t bin_size[NBIN + 1];
    ModelState model;
} Instance;

/* The model: every output from the inputs, parameters and m->time (set_string for Strings). */
static void model_outputs(Instance *m);
/* After a step has advanced m->time: OK, or Warning (logged), or *terminate set. */
static fmi3Status model_step(Instance *m, fmi3Boolean *terminate);

static const char *state_name(State s) {
    switch (s) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INIT: return "InitializationMode";
    case ST_STEP: return "StepMode";
    case ST_TERMINATED: return "Terminated";
    case ST_CONFIG: return "ConfigurationMode";
    default: return "Error";
    }
}

static void logf3(Instance *m, fmi3Status status, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    if (m == NULL || m->logger == NULL || (status == fmi3OK && !m->logging))
        return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    m->logger(m->env, status, status == fmi3OK ? "logEvents" : "logStatusError", msg);
}

static fmi3Status unsupported(fmi3Instance instance, const char *fn) {
    logf3((Instance *)instance, fmi3Error, "%s: not supported", fn);
    return fmi3Error;
}

static bool allowed(Instance *m, const char *fn, int states) {
    if (m == NULL)
        return false;
    if (m->state & states)
        return true;
    logf3(m, fmi3Error, "%s: illegal call in state %s", fn, state_name(m->state));
    return false;
}

/* A String value of the instance, copied (the previous one freed after the copy). */
static void set_string(Instance *m, size_t k, const char *text) {
    char *copy = strdup(text ? text : "");
    free(m->str[k]);
    m->str[k] = copy;
}

/* A Binary value of the instance, copied (at most MAX_BINARY bytes: the caller checked). */
static void set_binary(Instance *m, size_t k, const fmi3Byte *bytes, size_t n) {
    memmove(m->bin[k], bytes, n);
    m->bin_size[k] = n;
}

/* The bytes of a hex text ("0a1b"), into a Binary value of the instance. */
static void set_binary_hex(Instance *m, size_t k, const char *hex) {
    size_t n = 0;
    unsigned byte;
    while (hex && n < MAX_BINARY && sscanf(hex + 2 * n, "%2x", &byte) == 1)
        m->bin[k][n++] = (fmi3Byte)byte;
    m->bin_size[k] = n;
}

/* The number of values of a variable now: its size, or its structural parameter's value. */
static size_t var_size(const Instance *m, fmi3ValueReference vr) {
    const VarInfo *v = &VARS[vr];
    return v->sized_by ? (size_t)m->u64[VARS[v->sized_by].offset] : v->size;
}

static void load_starts(Instance *m) {
    size_t k;
    memcpy(m->f32, F32_START, sizeof m->f32);
    memcpy(m->i8, I8_START, sizeof m->i8);
    memcpy(m->u8, U8_START, sizeof m->u8);
    memcpy(m->i16, I16_START, sizeof m->i16);
    memcpy(m->u16, U16_START, sizeof m->u16);
    memcpy(m->u32, U32_START, sizeof m->u32);
    memcpy(m->u64, U64_START, sizeof m->u64);
    for (k = 0; k < NBIN; k++)
        set_binary_hex(m, k, BIN_START[k]);
    memcpy(m->f64, F64_START, sizeof m->f64);
    memcpy(m->i32, I32_START, sizeof m->i32);
    memcpy(m->i64, I64_START, sizeof m->i64);
    memcpy(m->b, BOOL_START, sizeof m->b);
    for (k = 0; k < NSTR; k++)
        set_string(m, k, STR_START[k]);
    memset(&m->model, 0, sizeof m->model);
    m->steps = 0;
    m->start = m->time = 0.0;
}

/* The value references are known, of type ``type`` and hold nValues values together. */
static bool check_refs(Instance *m, const char *fn, const fmi3ValueReference vr[], size_t nvr,
                       size_t nValues, VarType type) {
    size_t i, total = 0;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= NVARS || VARS[vr[i]].type != type) {
            logf3(m, fmi3Error, "%s: value reference %u is %s", fn, (unsigned)vr[i],
                  vr[i] >= NVARS ? "unknown" : "a variable of another type");
            return false;
        }
        total += var_size(m, vr[i]);
    }
    if (total != nValues) {
        logf3(m, fmi3Error, "%s: expected nValues = %zu (the variables' sizes), got %zu", fn, total, nValues);
        return false;
    }
    return true;
}

/* Each value reference may be set now: an input, a tunable parameter, a fixed parameter
 * before the end of initialisation, or a structural parameter in Configuration Mode. */
static bool check_settable(Instance *m, const char *fn, const fmi3ValueReference vr[], size_t nvr) {
    size_t i;
    for (i = 0; i < nvr; i++) {
        const VarInfo *v = &VARS[vr[i]];
        bool early = m->state & (ST_INSTANTIATED | ST_INIT);
        bool ok = v->causality == CA_INPUT || (v->causality == CA_PARAMETER && (v->tunable || early)) ||
                  (v->causality == CA_STRUCTURAL && (m->state & ST_CONFIG));
        if (!ok) {
            logf3(m, fmi3Error, "%s: variable %s cannot be set in state %s", fn, v->name, state_name(m->state));
            return false;
        }
    }
    return true;
}

/* A UInt64 structural parameter that sizes arrays is set to 1 .. the smallest of their
 * largest sizes (every other type and variable: nothing to check). */
static bool check_sizes_TY_UINT64(Instance *m, const fmi3ValueReference vr[], size_t nvr, const void *values) {
    const fmi3UInt64 *v = (const fmi3UInt64 *)values;
    size_t i, k, n = 0;
    for (i = 0; i < nvr; n += var_size(m, vr[i]), i++)
        for (k = 0; k < NVARS; k++)
            if (VARS[k].sized_by == vr[i] && vr[i] != 0 && (v[n] < 1 || v[n] > VARS[k].size)) {
                logf3(m, fmi3Error, "fmi3SetUInt64: %s = %llu: expected 1 to %zu (the largest size of %s)",
                      VARS[vr[i]].name, (unsigned long long)v[n], VARS[k].size, VARS[k].name);
                return false;
            }
    return true;
}
#define NO_SIZES(TY) \
    static bool check_sizes_##TY(Instance *m, const fmi3ValueReference vr[], size_t nvr, const void *values) { \
        (void)m, (void)vr, (void)nvr, (void)values;                                                              \
        return true;                                                                                             \
    }
NO_SIZES(TY_FLOAT64)
NO_SIZES(TY_INT32)
NO_SIZES(TY_INT64)
NO_SIZES(TY_BOOLEAN)
NO_SIZES(TY_FLOAT32)
NO_SIZES(TY_INT8)
NO_SIZES(TY_UINT8)
NO_SIZES(TY_INT16)
NO_SIZES(TY_UINT16)
NO_SIZES(TY_UINT32)

#define GET_SET(TYPE, CTYPE, TY, STORE)                                                         \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             CTYPE values[], size_t nValues) {                                \
        Instance *m = (Instance *)instance;                                                    \
        size_t i, j, n = 0;                                                                    \
        if (!allowed(m, "fmi3Get" #TYPE, ST_CONFIG | ST_INIT | ST_STEP | ST_TERMINATED) ||     \
            !check_refs(m, "fmi3Get" #TYPE, vr, nvr, nValues, TY))                             \
            return fmi3Error;                                                                  \
        model_outputs(m);                                                                      \
        for (i = 0; i < nvr; i++)                                                              \
            for (j = 0; j < var_size(m, vr[i]); j++)                                           \
                values[n++] = STORE[VARS[vr[i]].offset + j];                                   \
        return fmi3OK;                                                                         \
    }                                                                                          \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const CTYPE values[], size_t nValues) {                          \
        Instance *m = (Instance *)instance;                                                    \
        size_t i, j, n = 0;                                                                    \
        if (!allowed(m, "fmi3Set" #TYPE, ST_INSTANTIATED | ST_CONFIG | ST_INIT | ST_STEP) ||   \
            !check_refs(m, "fmi3Set" #TYPE, vr, nvr, nValues, TY) ||                           \
            !check_settable(m, "fmi3Set" #TYPE, vr, nvr) ||                                    \
            !check_sizes_##TY(m, vr, nvr, (const void *)values))                               \
            return fmi3Error;                                                                  \
        for (i = 0; i < nvr; i++)                                                              \
            for (j = 0; j < var_size(m, vr[i]); j++)                                           \
                STORE[VARS[vr[i]].offset + j] = values[n++];                                   \
        return fmi3OK;                                                                         \
    }

GET_SET(Float64, fmi3Float64, TY_FLOAT64, m->f64)
GET_SET(Int32, fmi3Int32, TY_INT32, m->i32)
GET_SET(Int64, fmi3Int64, TY_INT64, m->i64)
GET_SET(Boolean, fmi3Boolean, TY_BOOLEAN, m->b)
GET_SET(Float32, fmi3Float32, TY_FLOAT32, m->f32)
GET_SET(Int8, fmi3Int8, TY_INT8, m->i8)
GET_SET(UInt8, fmi3UInt8, TY_UINT8, m->u8)
GET_SET(Int16, fmi3Int16, TY_INT16, m->i16)
GET_SET(UInt16, fmi3UInt16, TY_UINT16, m->u16)
GET_SET(UInt32, fmi3UInt32, TY_UINT32, m->u32)
GET_SET(UInt64, fmi3UInt64, TY_UINT64, m->u64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    Instance *m = (Instance *)instance;
    size_t i, j, n = 0;
    if (!allowed(m, "fmi3GetBinary", ST_CONFIG | ST_INIT | ST_STEP | ST_TERMINATED) ||
        !check_refs(m, "fmi3GetBinary", vr, nvr, nValues, TY_BINARY))
        return fmi3Error;
    model_outputs(m);
    for (i = 0; i < nvr; i++)
        for (j = 0; j < var_size(m, vr[i]); j++, n++) {
            values[n] = m->bin[VARS[vr[i]].offset + j];
            valueSizes[n] = m->bin_size[VARS[vr[i]].offset + j];
        }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    Instance *m = (Instance *)instance;
    size_t i, j, n = 0;
    if (!allowed(m, "fmi3SetBinary", ST_INSTANTIATED | ST_CONFIG | ST_INIT | ST_STEP) ||
        !check_refs(m, "fmi3SetBinary", vr, nvr, nValues, TY_BINARY) ||
        !check_settable(m, "fmi3SetBinary", vr, nvr))
        return fmi3Error;
    for (i = 0; i < nValues; i++)
        if (valueSizes[i] > MAX_BINARY || (valueSizes[i] > 0 && values[i] == NULL)) {
            logf3(m, fmi3Error, "fmi3SetBinary: value %zu has %zu bytes (at most %d, not NULL)", i, valueSizes[i],
                  MAX_BINARY);
            return fmi3Error;
        }
    for (i = 0; i < nvr; i++)
        for (j = 0; j < var_size(m, vr[i]); j++, n++)
            set_binary(m, VARS[vr[i]].offset + j, values[n], valueSizes[n]);
    return fmi3OK;
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    if (!allowed(m, "fmi3EnterConfigurationMode", ST_INSTANTIATED))
        return fmi3Error;
    m->state = ST_CONFIG;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    if (!allowed(m, "fmi3ExitConfigurationMode", ST_CONFIG))
        return fmi3Error;
    m->state = ST_INSTANTIATED;
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    Instance *m = (Instance *)instance;
    size_t i, j, n = 0;
    if (!allowed(m, "fmi3GetString", ST_CONFIG | ST_INIT | ST_STEP | ST_TERMINATED) ||
        !check_refs(m, "fmi3GetString", vr, nvr, nValues, TY_STRING))
        return fmi3Error;
    model_outputs(m);
    for (i = 0; i < nvr; i++)
        for (j = 0; j < var_size(m, vr[i]); j++)
            values[n++] = m->str[VARS[vr[i]].offset + j];
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    Instance *m = (Instance *)instance;
    size_t i, j, n = 0;
    if (!allowed(m, "fmi3SetString", ST_INSTANTIATED | ST_CONFIG | ST_INIT | ST_STEP) ||
        !check_refs(m, "fmi3SetString", vr, nvr, nValues, TY_STRING) ||
        !check_settable(m, "fmi3SetString", vr, nvr))
        return fmi3Error;
    for (i = 0; i < nvr; i++)
        for (j = 0; j < var_size(m, vr[i]); j++)
            set_string(m, VARS[vr[i]].offset + j, values[n++]);
    return fmi3OK;
}

const char *fmi3GetVersion(void) {
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    Instance *m = (Instance *)instance;
    (void)nCategories;
    (void)categories;
    if (m == NULL)
        return fmi3Error;
    m->logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *m;
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_TOKEN) != 0) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: wrong instantiationToken");
        return NULL;
    }
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: event mode is not supported");
        return NULL;
    }
    m = calloc(1, sizeof *m);
    if (m == NULL)
        return NULL;
    m->name = strdup(instanceName ? instanceName : MODEL_NAME);
    m->env = instanceEnvironment;
    m->logger = logMessage;
    m->logging = loggingOn;
    m->state = ST_INSTANTIATED;
    load_starts(m);
    logf3(m, fmi3OK, "%s instantiated", m->name);
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "model exchange is not supported");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "scheduled execution is not supported");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    size_t k;
    if (m == NULL)
        return;
    for (k = 0; k < NSTR; k++)
        free(m->str[k]);
    free(m->name);
    free(m);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *m = (Instance *)instance;
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!allowed(m, "fmi3EnterInitializationMode", ST_INSTANTIATED))
        return fmi3Error;
    m->start = m->time = startTime;
    m->state = ST_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    if (!allowed(m, "fmi3ExitInitializationMode", ST_INIT))
        return fmi3Error;
    m->state = ST_STEP;
    logf3(m, fmi3OK, "%s initialized at t = %g", m->name, m->time);
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return allowed((Instance *)instance, "fmi3EnterStepMode", ST_STEP) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    if (!allowed(m, "fmi3Terminate", ST_INIT | ST_STEP))
        return fmi3Error;
    m->state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *m = (Instance *)instance;
    if (m == NULL)
        return fmi3Error;
    load_starts(m);
    m->state = ST_INSTANTIATED;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *m = (Instance *)instance;
    fmi3Boolean terminate = fmi3False;
    fmi3Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi3DoStep", ST_STEP))
        return fmi3Error;
    if (!(communicationStepSize > 0.0) ||
        fabs(currentCommunicationPoint - m->time) > 1e-9 * fmax(1.0, fabs(m->time))) {
        logf3(m, fmi3Error, "fmi3DoStep: expected a step > 0 from t = %.17g, got h = %g from t = %.17g",
              m->time, communicationStepSize, currentCommunicationPoint);
        return fmi3Error;
    }
    m->steps++;
    m->time = currentCommunicationPoint + communicationStepSize;
    status = model_step(m, &terminate);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = terminate;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = m->time;
    return status;
}

#include "fmu3_unsupported.h"

#endif
