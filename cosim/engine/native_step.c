/* One base step of the cosim master in C (see cosim/native.py).
 *
 * The Python master calls cosim_step once per base step instead of making three ctypes
 * calls per component (set, step, get) and the glue between them. The semantics are
 * exactly those of the Python loop in cosim/master.py:
 *
 *   Gauss-Seidel: for each due component in order: copy its inputs from the exchange
 *   buffer, set them, step (t, h), get its outputs into the buffer, finite check.
 *   Jacobi: first the inputs of every due component, then the steps.
 *
 * A component is FMI 2.0 (fmi3 == NULL: fmi2SetReal, fmi2DoStep, fmi2GetReal) or FMI 3.0
 * (fmi3 points at its fmi3DoStep out-arguments; set_real, do_step, get_real then hold
 * fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64, called with nValues = the count of value
 * references: scalar Float64 variables only).
 *
 * Returns 0, or 4 * (index + 1) + code for the first failing component: code 1 set,
 * 2 step, 3 get (the FMI status in *status), 0 a non-finite output. An FMI 3.0 step that
 * returns terminateSimulation true with a status of at most Warning ends the run after
 * its outputs were read (and checked): code 2 with *status = COSIM_ENDED and its record's
 * `ended` set, as cosim/engine/fmi3.py's do_step reports it (cosim.engine.faults.ENDED).
 */
#include <stdbool.h>
#include <stddef.h>

/* not an FMI status: the step ended the simulation, its outputs are read (faults.ENDED) */
#define COSIM_ENDED 6

typedef int (*cosim_do_step_t)(void*, double, double, int);
typedef int (*cosim_get_real_t)(void*, const unsigned int*, size_t, double*);
typedef int (*cosim_set_real_t)(void*, const unsigned int*, size_t, const double*);

/* FMI 3.0 (fmi3Instance, fmi3ValueReference = uint32, fmi3Boolean = bool) */
typedef int (*cosim_do_step3_t)(void*, double, double, bool, bool*, bool*, bool*, double*);
typedef int (*cosim_get_float64_t)(void*, const unsigned int*, size_t, double*, size_t);
typedef int (*cosim_set_float64_t)(void*, const unsigned int*, size_t, const double*, size_t);

typedef struct { /* fmi3DoStep's out-arguments, and whether the FMU ended the simulation */
    bool event_handling_needed;
    bool terminate_simulation;
    bool early_return;
    double last_successful_time;
    int ended;
} cosim_fmi3_step;

typedef struct {
    void* c;
    union { cosim_do_step_t fmi2; cosim_do_step3_t fmi3; } do_step;
    union { cosim_get_real_t fmi2; cosim_get_float64_t fmi3; } get_real;
    union { cosim_set_real_t fmi2; cosim_set_float64_t fmi3; } set_real;
    const unsigned int* in_vrs;
    size_t n_in;
    double* in_vals;
    const size_t* copy_src;  /* buffer slots */
    const size_t* copy_dst;  /* positions in in_vals */
    size_t n_copies;
    const unsigned int* out_vrs;
    size_t n_out;
    double* out_vals;
    double h;
    long ratio;
    const double* copy_scale;  /* NULL, or a unit conversion per copy: */
    const double* copy_offset; /* in_vals[dst] = scale * buf[src] + offset */
    cosim_fmi3_step* fmi3;     /* NULL: an FMI 2.0 component */
} cosim_comp;

static int cosim_set_inputs(const cosim_comp* p, const double* buf)
{
    size_t k;
    if (p->copy_scale) {
        for (k = 0; k < p->n_copies; k++)
            p->in_vals[p->copy_dst[k]] = p->copy_scale[k] * buf[p->copy_src[k]] + p->copy_offset[k];
    } else {
        for (k = 0; k < p->n_copies; k++)
            p->in_vals[p->copy_dst[k]] = buf[p->copy_src[k]];
    }
    if (!p->fmi3)
        return p->set_real.fmi2(p->c, p->in_vrs, p->n_in, p->in_vals);
    return p->set_real.fmi3(p->c, p->in_vrs, p->n_in, p->in_vals, p->n_in);
}

/* The step's status (an FMI 3.0 step that ends the simulation: COSIM_ENDED, `ended` set). */
static int cosim_do_step(const cosim_comp* p, double t)
{
    cosim_fmi3_step* o = p->fmi3;
    int st;
    if (!o)
        return p->do_step.fmi2(p->c, t, p->h, 1);
    st = p->do_step.fmi3(p->c, t, p->h, true, &o->event_handling_needed, &o->terminate_simulation,
                         &o->early_return, &o->last_successful_time);
    if (o->terminate_simulation && st < 2) {
        o->ended = 1;
        return COSIM_ENDED;
    }
    return st;
}

static int cosim_get_outputs(const cosim_comp* p)
{
    if (!p->fmi3)
        return p->get_real.fmi2(p->c, p->out_vrs, p->n_out, p->out_vals);
    return p->get_real.fmi3(p->c, p->out_vrs, p->n_out, p->out_vals, p->n_out);
}

long cosim_step(const cosim_comp* comps, size_t n, double t, long j, int jacobi,
                const double* buf, int* status)
{
    size_t i, k;
    int st;
    if (jacobi) {
        for (i = 0; i < n; i++) {
            const cosim_comp* p = comps + i;
            if (j % p->ratio || !p->n_in)
                continue;
            st = cosim_set_inputs(p, buf);
            if (st > 1) {
                *status = st;
                return 4 * (long)(i + 1) + 1;
            }
        }
    }
    for (i = 0; i < n; i++) {
        const cosim_comp* p = comps + i;
        if (j % p->ratio)
            continue;
        if (!jacobi && p->n_in) {
            st = cosim_set_inputs(p, buf);
            if (st > 1) {
                *status = st;
                return 4 * (long)(i + 1) + 1;
            }
        }
        st = cosim_do_step(p, t);
        if (st > 1 && st != COSIM_ENDED) {
            *status = st;
            return 4 * (long)(i + 1) + 2;
        }
        if (p->n_out) {
            int got = cosim_get_outputs(p);
            if (got > 1) {
                *status = got;
                return 4 * (long)(i + 1) + 3;
            }
            for (k = 0; k < p->n_out; k++) {
                double v = p->out_vals[k];
                if (!(v - v == 0.0)) /* NaN or infinite (compiled without fast-math) */
                    return 4 * (long)(i + 1);
            }
        }
        if (st == COSIM_ENDED) { /* its outputs read: the run keeps them as its last row */
            *status = st;
            return 4 * (long)(i + 1) + 2;
        }
    }
    return 0;
}
