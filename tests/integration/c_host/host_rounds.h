/* The rounds both C test hosts drive: reload_host.c (FMI 2.0) and fmi3_host.c (FMI 3.0).
 *
 * For every FMU in turn, `rounds` times: load it and the next FMU, start two instances of it
 * and one of the next (all alive together), step each `steps` times, stop them, and dlclose
 * both libraries; then every FMU once more, its library left loaded until exit, as a host that
 * never unloads. Returns the number of instances run.
 *
 * The including host defines, before the #include: `Fmu`, `Api` (with its `void *lib`),
 * `Instance` (its FMI version's instance type), `FAIL(...)`, and `load`, `start`, `run`, `stop`.
 */
#ifndef HOST_ROUNDS_H
#define HOST_ROUNDS_H

static long run_rounds(long rounds, long steps, const Fmu *fmus, long n) {
    long instances = 0;
    for (long r = 0; r < rounds; r++) {
        for (long i = 0; i < n; i++) {
            const Fmu *fa = &fmus[i], *fb = &fmus[(i + 1) % n];
            Api a = load(fa), b = load(fb);
            Instance a1 = start(&a, fa, "first"), a2 = start(&a, fa, "second"), b1 = start(&b, fb, "other");
            run(&a, fa, a1, steps);
            run(&b, fb, b1, steps);
            run(&a, fa, a2, steps);
            stop(&a, fa, a2);
            stop(&b, fb, b1);
            stop(&a, fa, a1);
            instances += 3;
            if (dlclose(b.lib) || dlclose(a.lib)) FAIL("dlclose: %s", dlerror());
        }
    }
    for (long i = 0; i < n; i++) {
        Api a = load(&fmus[i]);
        const Fmu *f = &fmus[i];
        Instance c = start(&a, f, "last");
        run(&a, f, c, steps);
        stop(&a, f, c);
        instances++;
    }
    return instances;
}

#endif
