/* The FMU-state checks both C state hosts make: state_host2.c (FMI 2.0) and state_host3.c (FMI 3.0).
 *
 * usage: HOST MODE UNZIPDIR MODEL_ID TOKEN T0 H IN_VRS OUT_VRS N_BEFORE N_AFTER [FILE]
 *   an extracted FMU (its binary binaries/<platform>/MODEL_ID.so), its GUID or instantiation
 *   token, the start time T0 and step H, the Real/Float64 inputs IN_VRS ("1,2", or "-" for none)
 *   and outputs OUT_VRS ("3,4"), and two step counts. Before the step k (k = 0, 1, ...) from
 *   T0 + k H, input i is set to input_value(i, k), the same schedule in every mode.
 *
 * MODE:
 *   continue  instantiate, initialise at T0, N_BEFORE steps, print the point, then N_AFTER steps
 *             each printed: the run that simply continues;
 *   restore   the same N_BEFORE steps, get the FMU state, terminate and free the instance,
 *             instantiate a new one (not initialised), set the state into it, free the state,
 *             print the point and the N_AFTER steps;
 *   save      the N_BEFORE steps, the FMU state serialised into FILE, the instance freed;
 *   load      a new instance (not initialised) in this process, the state deserialised from
 *             FILE and set, freed, then the point and the N_AFTER steps printed.
 * A printed point: "k LAST OUT..." with k the number of steps done, LAST the last successful time
 * (FMI 2.0: fmi2GetRealStatus; FMI 3.0: fmi3DoStep's lastSuccessfulTime, "-" at the restored
 * point, which no FMI 3.0 call reports) and the outputs, every double as C's %a (exact). So the
 * lines of continue, restore and load after the N_BEFORE steps must be equal, byte for byte.
 * Any status above Warning, a NULL instance or a bad argument ends the host with exit code 3 and
 * the call on stderr (the layer's log messages go to stderr too).
 *
 * The including host defines `Inst` (its instance type) and `State` (its FMU state type) and
 * FAIL(...) before the #include, and the functions declared below after it.
 */
#ifndef STATE_HOST_H
#define STATE_HOST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_VRS 64

typedef struct {
    char lib[4608], uri[4300], token[256], file[4096];
    double t0, h;
    unsigned in[MAX_VRS], out[MAX_VRS];
    size_t n_in, n_out;
    long before, after;
} Run;

/* what each host defines (exiting through FAIL on any status above Warning) */
static void set_paths(Run *r, const char *dir, const char *id); /* r->lib and r->uri of the FMU */
static void load(const Run *r);                                  /* its library and functions */
static Inst fresh(const Run *r, const char *name);               /* instantiated */
static Inst started(const Run *r, const char *name);             /* and initialised at r->t0 */
static void set_inputs(Inst c, const unsigned vr[], const double v[], size_t n);
static void get_outputs(Inst c, const unsigned vr[], double out[], size_t n);
static void step(Inst c, double t, double h, double *last);     /* *last: its lastSuccessfulTime, if known */
static void print_last(Inst c, double last);                     /* the last successful time */
static State get_state(Inst c);
static void set_state(Inst c, State s);
static void free_state(Inst c, State s);
static void save_state(Inst c, State s, const char *file);       /* serialised into file */
static State load_state(Inst c, const char *file);               /* deserialised from file */
static void stop(Inst c);                                        /* terminated and freed */

/* the value of input i before step k: a schedule that differs step by step */
static double input_value(size_t i, long k) {
    return 0.5 + 0.25 * (double)i + 0.125 * (double)(k % 7) - 0.0625 * (double)(k % 3);
}

static size_t parse_vrs(const char *text, unsigned vrs[]) {
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char *copy = strdup(text);
    for (char *tok = strtok(copy, ","); tok && n < MAX_VRS; tok = strtok(NULL, ",")) vrs[n++] = (unsigned)strtoul(tok, NULL, 10);
    free(copy);
    return n;
}

static void print_point(Inst c, const Run *r, long k, double last) {
    double out[MAX_VRS];
    get_outputs(c, r->out, out, r->n_out);
    printf("%ld ", k);
    print_last(c, last);
    for (size_t i = 0; i < r->n_out; i++) printf(" %a", out[i]);
    putchar('\n');
}

/* steps k = from .. to - 1, each printed when `print` */
static void run_steps(Inst c, const Run *r, long from, long to, int print) {
    for (long k = from; k < to; k++) {
        double v[MAX_VRS], last = NAN;
        for (size_t i = 0; i < r->n_in; i++) v[i] = input_value(i, k);
        if (r->n_in) set_inputs(c, r->in, v, r->n_in);
        step(c, r->t0 + (double)k * r->h, r->h, &last);
        if (print) print_point(c, r, k + 1, last);
    }
}

static Inst run_before(const Run *r) {
    Inst c = started(r, "saved");
    run_steps(c, r, 0, r->before, 0);
    return c;
}

static void run_after(Inst c, const Run *r) {
    print_point(c, r, r->before, NAN);
    run_steps(c, r, r->before, r->before + r->after, 1);
    stop(c);
}

static int state_main(int argc, char **argv) {
    if (argc < 11) FAIL("usage: see state_host.h");
    Run r;
    memset(&r, 0, sizeof r);
    const char *mode = argv[1];
    set_paths(&r, argv[2], argv[3]);
    snprintf(r.token, sizeof r.token, "%s", argv[4]);
    r.t0 = atof(argv[5]);
    r.h = atof(argv[6]);
    r.n_in = parse_vrs(argv[7], r.in);
    r.n_out = parse_vrs(argv[8], r.out);
    r.before = atol(argv[9]);
    r.after = atol(argv[10]);
    if (argc > 11) snprintf(r.file, sizeof r.file, "%s", argv[11]);
    load(&r);
    if (strcmp(mode, "continue") == 0) {
        Inst c = run_before(&r);
        run_after(c, &r);
    } else if (strcmp(mode, "restore") == 0) {
        Inst a = run_before(&r);
        State s = get_state(a);
        stop(a);
        Inst b = fresh(&r, "restored");
        set_state(b, s);
        free_state(b, s);
        run_after(b, &r);
    } else if (strcmp(mode, "save") == 0 && r.file[0]) {
        Inst a = run_before(&r);
        State s = get_state(a);
        save_state(a, s, r.file);
        free_state(a, s);
        stop(a);
    } else if (strcmp(mode, "load") == 0 && r.file[0]) {
        Inst b = fresh(&r, "loaded");
        State s = load_state(b, r.file);
        set_state(b, s);
        free_state(b, s);
        run_after(b, &r);
    } else {
        FAIL("unknown mode %s (or no FILE)", mode);
    }
    return 0;
}

#endif
