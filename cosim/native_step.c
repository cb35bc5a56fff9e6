/* One base step of the cosim master in C (see cosim/native.py).
 *
 * The Python master calls cosim_step once per base step instead of making three ctypes
 * calls per component (fmi2SetReal, fmi2DoStep, fmi2GetReal) and the glue between them.
 * The semantics are exactly those of the Python loop in cosim/master.py:
 *
 *   Gauss-Seidel: for each due component in order: copy its inputs from the exchange
 *   buffer, fmi2SetReal, fmi2DoStep(t, h), fmi2GetReal into the buffer, finite check.
 *   Jacobi: first the inputs of every due component, then the steps.
 *
 * Returns 0, or 4 * (index + 1) + code for the first failing component: code 1 setReal,
 * 2 doStep, 3 getReal (the FMI status in *status), 0 a non-finite output.
 */
#include <stddef.h>

typedef int (*cosim_do_step_t)(void*, double, double, int);
typedef int (*cosim_get_real_t)(void*, const unsigned int*, size_t, double*);
typedef int (*cosim_set_real_t)(void*, const unsigned int*, size_t, const double*);

typedef struct {
    void* c;
    cosim_do_step_t do_step;
    cosim_get_real_t get_real;
    cosim_set_real_t set_real;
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
    return p->set_real(p->c, p->in_vrs, p->n_in, p->in_vals);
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
        st = p->do_step(p->c, t, p->h, 1);
        if (st > 1) {
            *status = st;
            return 4 * (long)(i + 1) + 2;
        }
        if (p->n_out) {
            st = p->get_real(p->c, p->out_vrs, p->n_out, p->out_vals);
            if (st > 1) {
                *status = st;
                return 4 * (long)(i + 1) + 3;
            }
            for (k = 0; k < p->n_out; k++) {
                double v = p->out_vals[k];
                if (!(v - v == 0.0)) /* NaN or infinite (compiled without fast-math) */
                    return 4 * (long)(i + 1);
            }
        }
    }
    return 0;
}
