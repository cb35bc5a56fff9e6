/* Types3: a parameter, an input and an output of each FMI 3.0 type the master exchanges beyond
 * Float64 and Int32's first tests (see ../README.md).
 *
 *   y_f32 = p_f32 * u_f32 + t          Float32 arithmetic (t rounded to Float32 first)
 *   y_X   = u_X + p_X + steps          X = i8 u8 i16 u16 i32 u32 i64 u64: wrapping, modulo
 *                                      2^bits (two's complement for the signed types)
 *   y_bin = p_bin ++ u_bin ++ [steps mod 256]   Binary, the bytes one after the other
 *
 * tick, an input Clock, is never used (fmi3GetClock/SetClock: "not supported").
 *
 * The start values put p_u8 + u_u8 and p_u32 + u_u32 five below their wrap, p_i64 at
 * 2^53 + 1 (not a double) and p_u64 above 2^63 - 1 (not an Int64).
 */
#define MODEL_NAME "Types3"
#define MODEL_TOKEN "{3c1e7a52-6b0d-4f89-a2c4-7d5e9f1b0a63}"
#define NVARS 32
#define NF64 1
#define NI32 3
#define NI64 3
#define NBOOL 0
#define NSTR 0
#define NF32 3
#define NI8 3
#define NU8 3
#define NI16 3
#define NU16 3
#define NU32 3
#define NU64 3
#define NBIN 3

typedef struct {
    int unused;
} ModelState;

#include "../fmu3_common.h"

/* storage offsets: 0 the parameter, 1 the input, 2 the output of each type */
static const VarInfo VARS[NVARS] = {
    {"time", TY_FLOAT64, CA_INDEPENDENT, 0, 0, 1},
    {"p_f32", TY_FLOAT32, CA_PARAMETER, 1, 0, 1},
    {"p_i8", TY_INT8, CA_PARAMETER, 1, 0, 1},
    {"p_u8", TY_UINT8, CA_PARAMETER, 1, 0, 1},
    {"p_i16", TY_INT16, CA_PARAMETER, 1, 0, 1},
    {"p_u16", TY_UINT16, CA_PARAMETER, 1, 0, 1},
    {"p_i32", TY_INT32, CA_PARAMETER, 1, 0, 1},
    {"p_u32", TY_UINT32, CA_PARAMETER, 1, 0, 1},
    {"p_i64", TY_INT64, CA_PARAMETER, 1, 0, 1},
    {"p_u64", TY_UINT64, CA_PARAMETER, 1, 0, 1},
    {"p_bin", TY_BINARY, CA_PARAMETER, 1, 0, 1},
    {"u_f32", TY_FLOAT32, CA_INPUT, 0, 1, 1},
    {"u_i8", TY_INT8, CA_INPUT, 0, 1, 1},
    {"u_u8", TY_UINT8, CA_INPUT, 0, 1, 1},
    {"u_i16", TY_INT16, CA_INPUT, 0, 1, 1},
    {"u_u16", TY_UINT16, CA_INPUT, 0, 1, 1},
    {"u_i32", TY_INT32, CA_INPUT, 0, 1, 1},
    {"u_u32", TY_UINT32, CA_INPUT, 0, 1, 1},
    {"u_i64", TY_INT64, CA_INPUT, 0, 1, 1},
    {"u_u64", TY_UINT64, CA_INPUT, 0, 1, 1},
    {"u_bin", TY_BINARY, CA_INPUT, 0, 1, 1},
    {"y_f32", TY_FLOAT32, CA_OUTPUT, 0, 2, 1},
    {"y_i8", TY_INT8, CA_OUTPUT, 0, 2, 1},
    {"y_u8", TY_UINT8, CA_OUTPUT, 0, 2, 1},
    {"y_i16", TY_INT16, CA_OUTPUT, 0, 2, 1},
    {"y_u16", TY_UINT16, CA_OUTPUT, 0, 2, 1},
    {"y_i32", TY_INT32, CA_OUTPUT, 0, 2, 1},
    {"y_u32", TY_UINT32, CA_OUTPUT, 0, 2, 1},
    {"y_i64", TY_INT64, CA_OUTPUT, 0, 2, 1},
    {"y_u64", TY_UINT64, CA_OUTPUT, 0, 2, 1},
    {"y_bin", TY_BINARY, CA_OUTPUT, 0, 2, 1},
    {"tick", TY_OTHER, CA_INPUT, 0, 0, 1},
};
static const fmi3Float64 F64_START[NF64 + 1] = {0.0};
static const fmi3Float32 F32_START[NF32 + 1] = {1.5f, 0.1f};
static const fmi3Int8 I8_START[NI8 + 1] = {-100, 20};
static const fmi3UInt8 U8_START[NU8 + 1] = {200, 50};
static const fmi3Int16 I16_START[NI16 + 1] = {-30000, 1000};
static const fmi3UInt16 U16_START[NU16 + 1] = {65000, 500};
static const fmi3Int32 I32_START[NI32 + 1] = {-2000000000, 7};
static const fmi3UInt32 U32_START[NU32 + 1] = {4000000000u, 294967290u};
static const fmi3Int64 I64_START[NI64 + 1] = {INT64_C(9007199254740993), 0};
static const fmi3UInt64 U64_START[NU64 + 1] = {UINT64_C(18446744073709551557), 2};
static const fmi3Boolean BOOL_START[NBOOL + 1] = {false};
static const char *const STR_START[NSTR + 1] = {""};
static const char *const BIN_START[NBIN + 1] = {"c0ffee", "00ff", ""};

/* u + p + steps modulo 2^bits of TYPE (computed unsigned: no signed overflow) */
#define WRAP_SUM(STORE, TYPE, UTYPE) \
    STORE[2] = (TYPE)(UTYPE)((UTYPE)STORE[1] + (UTYPE)STORE[0] + (UTYPE)(uint64_t)m->steps)

static void model_outputs(Instance *m) {
    size_t n0 = m->bin_size[0], n1 = m->bin_size[1];
    m->f64[0] = m->time;
    m->f32[2] = m->f32[0] * m->f32[1] + (fmi3Float32)m->time;
    WRAP_SUM(m->i8, fmi3Int8, uint8_t);
    WRAP_SUM(m->u8, fmi3UInt8, uint8_t);
    WRAP_SUM(m->i16, fmi3Int16, uint16_t);
    WRAP_SUM(m->u16, fmi3UInt16, uint16_t);
    WRAP_SUM(m->i32, fmi3Int32, uint32_t);
    WRAP_SUM(m->u32, fmi3UInt32, uint32_t);
    WRAP_SUM(m->i64, fmi3Int64, uint64_t);
    WRAP_SUM(m->u64, fmi3UInt64, uint64_t);
    if (n0 + n1 + 1 > MAX_BINARY)
        n1 = MAX_BINARY - 1 - (n0 < MAX_BINARY - 1 ? n0 : MAX_BINARY - 1);
    if (n0 > MAX_BINARY - 1)
        n0 = MAX_BINARY - 1;
    memcpy(m->bin[2], m->bin[0], n0);
    memcpy(m->bin[2] + n0, m->bin[1], n1);
    m->bin[2][n0 + n1] = (fmi3Byte)(m->steps & 0xff);
    m->bin_size[2] = n0 + n1 + 1;
}

static fmi3Status model_step(Instance *m, fmi3Boolean *terminate) {
    (void)m;
    (void)terminate;
    return fmi3OK;
}
