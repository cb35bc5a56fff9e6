/* Types: every FMI 2.0 type as parameter, input and output (see modelDescription.xml).
 *
 *   y      = gain * u                 (direct feed-through from u)
 *   count  = steps done + offset_i
 *   k_out  = k + 1                    (direct feed-through from k; wraps at INT_MAX)
 *   b_out  = not b                    (direct feed-through from b)
 *   s_len  = strlen(s)                (direct feed-through from s)
 *   m_out  = m                        (direct feed-through from m)
 *   toggle = false at start, flips at every step
 *   y_int  = (int)floor(y)            (0 for NaN, saturated at INT_MIN/INT_MAX)
 *   s_out  = s + "#" + steps done     (direct feed-through from s; a new string at every
 *                                      get, the previous one freed: a master must copy it)
 *
 * flag_p, label and mode_p are not used by the equations (read them back with fmi2Get*).
 */
#define MODEL_NAME "Types"
#define MODEL_GUID "{4d69fc2f-f6e8-4ade-9089-cd36e1374eb3}"

enum { GAIN, OFFSET_I, FLAG_P, LABEL, MODE_P, U, K, B, S, M, Y, COUNT, K_OUT, B_OUT, S_LEN, M_OUT, TOGGLE, Y_INT, S_OUT, NVARS };

typedef struct {
    int steps;
    int toggle;
} ModelState;

#include "../fmu_common.h"

static const VarInfo VARS[NVARS] = {
    [GAIN] = {"gain", TY_REAL, CA_PARAMETER, VA_FIXED, 2.0, 0, NULL, 0, 0},
    [OFFSET_I] = {"offset_i", TY_INTEGER, CA_PARAMETER, VA_TUNABLE, 0.0, 10, NULL, 0, 0},
    [FLAG_P] = {"flag_p", TY_BOOLEAN, CA_PARAMETER, VA_FIXED, 0.0, 1, NULL, 0, 0},
    [LABEL] = {"label", TY_STRING, CA_PARAMETER, VA_FIXED, 0.0, 0, "types", 0, 0},
    [MODE_P] = {"mode_p", TY_ENUM, CA_PARAMETER, VA_TUNABLE, 0.0, 2, NULL, 1, 3},
    [U] = {"u", TY_REAL, CA_INPUT, VA_CONTINUOUS, 1.25, 0, NULL, 0, 0},
    [K] = {"k", TY_INTEGER, CA_INPUT, VA_DISCRETE, 0.0, 3, NULL, 0, 0},
    [B] = {"b", TY_BOOLEAN, CA_INPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [S] = {"s", TY_STRING, CA_INPUT, VA_DISCRETE, 0.0, 0, "abc", 0, 0},
    [M] = {"m", TY_ENUM, CA_INPUT, VA_DISCRETE, 0.0, 3, NULL, 1, 3},
    [Y] = {"y", TY_REAL, CA_OUTPUT, VA_CONTINUOUS, 0.0, 0, NULL, 0, 0},
    [COUNT] = {"count", TY_INTEGER, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [K_OUT] = {"k_out", TY_INTEGER, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [B_OUT] = {"b_out", TY_BOOLEAN, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [S_LEN] = {"s_len", TY_INTEGER, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [M_OUT] = {"m_out", TY_ENUM, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 1, 3},
    [TOGGLE] = {"toggle", TY_BOOLEAN, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [Y_INT] = {"y_int", TY_INTEGER, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
    [S_OUT] = {"s_out", TY_STRING, CA_OUTPUT, VA_DISCRETE, 0.0, 0, NULL, 0, 0},
};

static void model_reset(Instance *inst) {
    inst->m.steps = 0;
    inst->m.toggle = 0;
}

static void model_calculate(Instance *inst) {
    double y = inst->r[GAIN] * inst->r[U];
    inst->r[Y] = y;
    inst->i[COUNT] = (int)((unsigned)inst->m.steps + (unsigned)inst->i[OFFSET_I]);
    inst->i[K_OUT] = (int)((unsigned)inst->i[K] + 1u);
    inst->i[B_OUT] = !inst->i[B];
    inst->i[S_LEN] = (int)strlen(inst->s[S] ? inst->s[S] : "");
    inst->i[M_OUT] = inst->i[M];
    inst->i[TOGGLE] = inst->m.toggle;
    char text[256];
    snprintf(text, sizeof text, "%s#%d", inst->s[S] ? inst->s[S] : "", inst->m.steps);
    if (inst->s[S_OUT] != NULL) inst->cb.freeMemory(inst->s[S_OUT]);
    inst->s[S_OUT] = copy_string(inst, text); /* NULL when out of memory: read as "" */
    inst->i[Y_INT] = isnan(y) ? 0 : y >= (double)INT_MAX ? INT_MAX : y <= (double)INT_MIN ? INT_MIN : (int)floor(y);
}

static fmi2Status model_do_step(Instance *inst, double t, double h) {
    (void)t;
    (void)h;
    inst->m.steps++;
    inst->m.toggle = !inst->m.toggle;
    return fmi2OK;
}
