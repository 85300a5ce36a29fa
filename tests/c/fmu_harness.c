/*
 * A plant FMU driven through its FMI 2.0 functions alone (compiled with its sources/, under
 * ASan/UBSan by tests/test_fmu.py): outputs and derivatives read in Initialization Mode equal
 * to the bit those after it; two Co-Simulation instances stepped together (identical to the
 * bit), one Model Exchange instance through its events with explicit Euler, bad calls
 * rejected; FMU states (get, run on, set, run again: the same bits; serialized, deserialized
 * into the other instance: the same bits; bad serialized states and the other kind's
 * refused). Usage: fmu_harness GUID NZ VR_U NU VR_Y,... NY NI [VR=VALUE ...] (VR_Y: the Real
 * outputs; VR=VALUE: inputs or parameters set in Initialization Mode). Prints "ok" and exits 0, or names the failed check, exit 1.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static int n_errors_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)category;
    (void)message;
    if (status == fmi2Error) ++n_errors_logged;
}

static int fail(const char *what)
{
    printf("FAILED: %s\n", what);
    return 1;
}

#define CHECK(cond, what) do { if (!(cond)) return fail(what); } while (0)
#define MAXV 4096

static fmi2ValueReference set_vr[MAXV];
static double set_val[MAXV];
static size_t n_set = 0;
static int g_nz, g_ni, g_ny;
static fmi2ValueReference g_vr_y[MAXV];
static double g_y_init[MAXV], g_y_after[MAXV], g_dz_init[MAXV], g_dz_after[MAXV];

/* Instantiate and initialize; the outputs (and ME derivatives) read in Initialization Mode,
 * as libcosim's observers do, must equal those read after it to the bit. */
static fmi2Component start(fmi2Type type, const char *guid, const fmi2CallbackFunctions *cb)
{
    const size_t ny = (size_t)g_ny, nz = (size_t)g_nz;
    fmi2Component c = fmi2Instantiate("harness", type, guid, "", cb, fmi2False, fmi2False);
    if (c == NULL) return NULL;
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return NULL;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return NULL;
    if (n_set && fmi2SetReal(c, set_vr, n_set, set_val) != fmi2OK) return NULL;
    if (fmi2GetReal(c, g_vr_y, ny, g_y_init) != fmi2OK) return NULL;
    if (type == fmi2ModelExchange && fmi2GetDerivatives(c, g_dz_init, nz) != fmi2OK) return NULL;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return NULL;
    if (fmi2GetReal(c, g_vr_y, ny, g_y_after) != fmi2OK) return NULL;
    if (memcmp(g_y_init, g_y_after, sizeof(double) * ny) != 0) {
        fail("outputs in Initialization Mode differ from those after it");
        return NULL;
    }
    if (type == fmi2ModelExchange) {
        if (fmi2GetDerivatives(c, g_dz_after, nz) != fmi2OK) return NULL;
        if (memcmp(g_dz_init, g_dz_after, sizeof(double) * nz) != 0) {
            fail("derivatives in Initialization Mode differ from those after it");
            return NULL;
        }
    }
    return c;
}

/* n explicit Euler steps of 1 ms of a Model Exchange instance through its time events */
static int me_steps(fmi2Component m, int n, double *t, double *z, fmi2EventInfo *ev)
{
    double dz[MAXV], ind[64];
    int i, k;
    for (k = 0; k < n; ++k) {
        fmi2Boolean enter_event = fmi2False, terminate = fmi2False;
        CHECK(fmi2GetDerivatives(m, dz, (size_t)g_nz) == fmi2OK, "derivatives");
        for (i = 0; i < g_nz; ++i) z[i] += 1e-3 * dz[i];
        *t += 1e-3;
        CHECK(fmi2SetTime(m, *t) == fmi2OK, "set time");
        CHECK(fmi2SetContinuousStates(m, z, (size_t)g_nz) == fmi2OK, "set states");
        CHECK(fmi2GetEventIndicators(m, ind, (size_t)g_ni) == fmi2OK, "indicators");
        for (i = 0; i < g_ni; ++i) CHECK(isfinite(ind[i]), "non-finite indicator");
        CHECK(fmi2CompletedIntegratorStep(m, fmi2True, &enter_event, &terminate) == fmi2OK,
              "completed step");
        if (*t >= ev->nextEventTime - 1e-12) {
            CHECK(fmi2EnterEventMode(m) == fmi2OK, "event mode");
            CHECK(fmi2NewDiscreteStates(m, ev) == fmi2OK, "event update");
            CHECK(ev->nextEventTime > *t, "next time event in the future");
            CHECK(fmi2EnterContinuousTimeMode(m) == fmi2OK, "continuous mode again");
            CHECK(fmi2GetContinuousStates(m, z, (size_t)g_nz) == fmi2OK, "states after event");
        }
    }
    return 0;
}

/* n communication steps of 0.05 s of a Co-Simulation instance from *t; its outputs into y */
static int cs_steps(fmi2Component c, int n, double *t, const fmi2ValueReference *vr, int ny,
                    double *y)
{
    int k;
    for (k = 0; k < n; ++k, *t += 0.05)
        CHECK(fmi2DoStep(c, *t, 0.05, fmi2True) == fmi2OK, "doStep");
    CHECK(fmi2GetReal(c, vr, (size_t)ny, y) == fmi2OK, "getReal");
    return 0;
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component a, b, m;
    fmi2ValueReference vr_y[MAXV], bad_vr;
    double ya[MAXV], yb[MAXV], yc[MAXV], z[MAXV], z_saved[MAXV], dz[MAXV], t = 0.0, t_saved;
    double t_b, nan_v = NAN;
    const char *guid;
    int nz, nu, ny, ni, vr_u, i, k, errors;
    fmi2EventInfo ev, ev_saved;
    fmi2FMUstate st, st2, cs_state;
    fmi2Byte *bytes;
    size_t size, cs_size;
    if (argc < 8) return fail("usage");
    guid = argv[1];
    nz = atoi(argv[2]);
    vr_u = atoi(argv[3]);
    nu = atoi(argv[4]);
    ny = atoi(argv[6]);
    ni = atoi(argv[7]);
    CHECK(nz > 0 && nz < MAXV && ny > 0 && ny < MAXV && nu > 0 && ni >= 0 && ni < 64, "sizes");
    g_nz = nz;
    g_ni = ni;
    for (i = 8; i < argc && n_set < MAXV; ++i) {
        char *eq = strchr(argv[i], '=');
        CHECK(eq != NULL, "VR=VALUE");
        set_vr[n_set] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        set_val[n_set++] = strtod(eq + 1, NULL);
    }
    g_ny = ny;
    {   /* VR_Y: the Real outputs' value references, comma-separated */
        const char *p = argv[5];
        for (i = 0; i < ny; ++i) {
            char *end;
            vr_y[i] = (fmi2ValueReference)strtoul(p, &end, 10);
            CHECK(end != p && (*end == ',' || (*end == '\0' && i == ny - 1)), "VR_Y list");
            p = end + (*end == ',');
            g_vr_y[i] = vr_y[i];
        }
    }

    /* two Co-Simulation instances, stepped in turn: the same outputs to the bit */
    a = start(fmi2CoSimulation, guid, &cb);
    b = start(fmi2CoSimulation, guid, &cb);
    CHECK(a != NULL && b != NULL, "instantiate and initialize CS");
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &cb, 0, 0) == NULL, "GUID");
    for (k = 0; k < 40; ++k, t += 0.05) {
        CHECK(fmi2DoStep(a, t, 0.05, fmi2True) == fmi2OK, "doStep a");
        CHECK(fmi2DoStep(b, t, 0.05, fmi2True) == fmi2OK, "doStep b");
        CHECK(fmi2GetReal(a, vr_y, (size_t)ny, ya) == fmi2OK, "getReal a");
        CHECK(fmi2GetReal(b, vr_y, (size_t)ny, yb) == fmi2OK, "getReal b");
        CHECK(memcmp(ya, yb, sizeof(double) * (size_t)ny) == 0, "instances differ");
        for (i = 0; i < ny; ++i) CHECK(isfinite(ya[i]), "non-finite output");
    }
    /* bad calls change nothing */
    errors = n_errors_logged;
    bad_vr = (fmi2ValueReference)vr_u;
    CHECK(fmi2SetReal(a, &bad_vr, 1, &nan_v) == fmi2Error, "NaN input accepted");
    CHECK(fmi2DoStep(a, t, -1.0, fmi2True) == fmi2Error, "negative step accepted");
    CHECK(fmi2DoStep(a, t + 1.0, 0.05, fmi2True) == fmi2Error, "wrong time accepted");
    bad_vr = 1000000u;
    CHECK(fmi2GetReal(a, &bad_vr, 1, ya) == fmi2Error, "unknown value reference accepted");
    CHECK(fmi2GetDerivatives(a, dz, (size_t)nz) == fmi2Error, "ME function on CS accepted");
    CHECK(n_errors_logged == errors + 5, "errors not logged");
    CHECK(fmi2DoStep(a, t, 0.05, fmi2True) == fmi2OK, "doStep after bad calls");
    CHECK(fmi2DoStep(b, t, 0.05, fmi2True) == fmi2OK, "doStep b after");
    CHECK(fmi2GetReal(a, vr_y, (size_t)ny, ya) == fmi2OK && fmi2GetReal(b, vr_y, (size_t)ny, yb)
          == fmi2OK && memcmp(ya, yb, sizeof(double) * (size_t)ny) == 0, "bad calls changed a");
    t += 0.05;
    /* FMU state: get, run on, set, run again: the same bits; serialized and deserialized
     * into instance b (another instance, its own time), which then runs the same */
    st = NULL;
    CHECK(fmi2GetFMUstate(a, &st) == fmi2OK && st != NULL, "CS get state");
    t_saved = t;
    CHECK(cs_steps(a, 10, &t, vr_y, ny, ya) == 0, "CS steps after the state");
    CHECK(fmi2SetFMUstate(a, st) == fmi2OK, "CS set state");
    t = t_saved;
    CHECK(cs_steps(a, 10, &t, vr_y, ny, yb) == 0, "CS steps again");
    CHECK(memcmp(ya, yb, sizeof(double) * (size_t)ny) == 0, "CS state restore differs");
    CHECK(fmi2GetFMUstate(a, &st) == fmi2OK, "CS get state again (reused)");
    CHECK(fmi2SerializedFMUstateSize(a, st, &size) == fmi2OK && size > 0, "CS size");
    bytes = (fmi2Byte *)malloc(size);
    CHECK(bytes != NULL, "malloc");
    CHECK(fmi2SerializeFMUstate(a, st, bytes, size) == fmi2OK, "serialize");
    fmi2FreeFMUstate(a, &st);
    CHECK(st == NULL, "freed state not NULL");
    st2 = NULL;
    CHECK(fmi2DeSerializeFMUstate(b, bytes, size, &st2) == fmi2OK && st2 != NULL,
          "deserialize");
    CHECK(fmi2SetFMUstate(b, st2) == fmi2OK, "set deserialized state");
    t_b = t;
    CHECK(cs_steps(a, 10, &t, vr_y, ny, ya) == 0, "CS steps a");
    CHECK(cs_steps(b, 10, &t_b, vr_y, ny, yc) == 0, "CS steps b from a's state");
    CHECK(memcmp(ya, yc, sizeof(double) * (size_t)ny) == 0, "deserialized state differs");
    /* bad serialized states change nothing */
    errors = n_errors_logged;
    st = NULL;
    CHECK(fmi2DeSerializeFMUstate(b, bytes, size - 1, &st) == fmi2Error && st == NULL,
          "short state accepted");
    bytes[0] ^= 0x55;
    CHECK(fmi2DeSerializeFMUstate(b, bytes, size, &st) == fmi2Error && st == NULL,
          "corrupt state accepted");
    bytes[0] ^= 0x55;
    CHECK(n_errors_logged == errors + 2, "state errors not logged");
    cs_state = st2;
    cs_size = size;
    fmi2Terminate(a);
    fmi2Terminate(b);
    fmi2FreeInstance(a);

    /* Model Exchange through its events, explicit Euler at 1 ms */
    m = start(fmi2ModelExchange, guid, &cb);
    CHECK(m != NULL, "instantiate and initialize ME");
    t = 0.0;
    ev.newDiscreteStatesNeeded = fmi2True;
    CHECK(fmi2NewDiscreteStates(m, &ev) == fmi2OK && ev.nextEventTimeDefined, "first event");
    CHECK(fmi2EnterContinuousTimeMode(m) == fmi2OK, "continuous mode");
    CHECK(fmi2GetContinuousStates(m, z, (size_t)nz) == fmi2OK, "get states");
    CHECK(me_steps(m, 200, &t, z, &ev) == 0, "ME steps");
    /* an FMU state mid-run: run on, return to it, run the same again: the same bits */
    st = NULL;
    CHECK(fmi2GetFMUstate(m, &st) == fmi2OK && st != NULL, "ME get state");
    t_saved = t;
    ev_saved = ev;
    memcpy(z_saved, z, sizeof(double) * (size_t)nz);
    CHECK(me_steps(m, 300, &t, z, &ev) == 0, "ME steps after the state");
    CHECK(fmi2GetReal(m, vr_y, (size_t)ny, ya) == fmi2OK, "ME outputs");
    CHECK(fmi2SetFMUstate(m, st) == fmi2OK, "ME set state");
    t = t_saved;
    ev = ev_saved;
    memcpy(z, z_saved, sizeof(double) * (size_t)nz);
    CHECK(me_steps(m, 300, &t, z, &ev) == 0, "ME steps again");
    CHECK(fmi2GetReal(m, vr_y, (size_t)ny, yb) == fmi2OK, "ME outputs again");
    CHECK(memcmp(ya, yb, sizeof(double) * (size_t)ny) == 0, "ME state restore differs");
    errors = n_errors_logged;
    CHECK(fmi2SetFMUstate(m, cs_state) == fmi2Error, "CS state accepted by ME");
    CHECK(fmi2SerializedFMUstateSize(m, st, &size) == fmi2OK && size == cs_size, "ME size");
    CHECK(n_errors_logged == errors + 1, "ME state error not logged");
    fmi2FreeFMUstate(m, &st);
    CHECK(st == NULL, "freed state not NULL");
    fmi2FreeFMUstate(m, &cs_state);
    free(bytes);
    CHECK(fmi2GetReal(m, vr_y, (size_t)ny, ya) == fmi2OK, "ME outputs");
    for (i = 0; i < ny; ++i) CHECK(isfinite(ya[i]), "non-finite ME output");
    CHECK(fmi2DoStep(m, t, 0.05, fmi2True) == fmi2Error, "CS function on ME accepted");
    fmi2Terminate(m);
    fmi2FreeInstance(m);
    fmi2FreeInstance(b);
    printf("ok\n");
    return 0;
}
