/* Property-based harness of a generated plant (issue 27), for tests/test_plant_props.py
 * (compiled there with ASan/UBSan; `make test-slow`). Random episodes -- flights with random
 * commands, settings, step lengths and advance(); injected faults (non-finite inputs, bad
 * settings, parameters and states, steps below the floor, blow-ups from huge rates); free
 * motion -- and after every call the guarantees of docs/plant.md ("Guarantees") as invariants:
 *   atomic: a call that fails leaves the instance byte for byte as it was (but for bad_index
 *           and limit) and returns a documented code;
 *   finite: every successful call leaves a finite state, and outputs / derivatives /
 *           event indicators that succeed are finite;
 *   masses: the liquid masses stay in [0, capacity] and never grow;
 *   time:   step(dt) advances t by dt (or less with TANK_EMPTIED), advance(dt) by dt;
 *   free motion (no thrust, gravity, loads; hinge damping >= 0): linear and angular
 *           momentum conserved, kinetic energy not growing (to RK4's error).
 * Usage: plant_props <steps> <seed>; prints "seed <seed>", one "ok"/"FAIL" line per
 * invariant with its count, and exits with the number of failures.
 * Build: -DSL_MODEL=<name> -DSL_UPPER=<NAME> -DSL_HEADER="<name>_plant.h".
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include SL_HEADER

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define FN(f) CAT(SL_MODEL, f)
#define M(x) CAT(SL_UPPER, x)
#define NZ M(PLANT_NZ)
#define NU M(PLANT_NU)
#define NS M(PLANT_NS)
#define NY M(PLANT_NY)
#define NG M(PLANT_NG)
#define NX M(NX)
#define NP M(NP)
#define NMODE M(N_MODES)

typedef FN(plant) plant;

static unsigned long long rng;

static double urand(double lo, double hi) /* xorshift64 */
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return lo + (hi - lo) * ((double)(rng >> 11) * (1.0 / 9007199254740992.0));
}

static int chance(double p) { return urand(0.0, 1.0) < p; }

static int starts(const char *s, const char *prefix)
{
    return strncmp(s, prefix, strlen(prefix)) == 0;
}

/* invariants: violations and checks counted, the first few violations printed */
enum { INV_ATOMIC, INV_CODE, INV_FINITE, INV_MASS, INV_TIME, INV_MOMENTUM, INV_ENERGY,
       INV_STIFF, N_INV };
static const char *const INV_NAME[N_INV] = {"atomic", "documented code", "finite",
                                            "masses", "time", "momentum", "energy",
                                            "stiff settings refused with their limit"};
static long n_check[N_INV], n_fail[N_INV];
static long n_code[16];  /* return codes seen, by -rc (0: success, 1: TANK_EMPTIED) */

static void inv(int which, int ok, const char *what, int rc, long step)
{
    ++n_check[which];
    if (ok) return;
    if (n_fail[which]++ < 5)
        printf("FAIL %s: %s rc %d at step %ld\n", INV_NAME[which], what, rc, step);
}

static int documented(int rc) { return rc >= -11 && rc <= 1; }

static long total_steps;
static plant before;

/* a call's result against the instance saved before it */
static void after_call(const plant *pl, int rc, const char *what)
{
    inv(INV_CODE, documented(rc), what, rc, total_steps);
    if (documented(rc)) ++n_code[rc < 0 ? -rc : rc];
    if (rc < 0) {
        plant cmp;
        memcpy(&cmp, pl, sizeof cmp);
        cmp.bad_index = before.bad_index;
        memcpy(&cmp.limit, &before.limit, sizeof cmp.limit);
        inv(INV_ATOMIC, memcmp(&cmp, &before, sizeof cmp) == 0, what, rc, total_steps);
    } else {
        int i, ok = 1;
        for (i = 0; i < NX; ++i) ok &= isfinite(pl->x[i]) != 0;
        for (i = 0; i < M(PLANT_N_TANKS); ++i) ok &= isfinite(pl->m[i]) && pl->m[i] >= 0.0;
        inv(INV_FINITE, ok && isfinite(pl->t), what, rc, total_steps);
    }
}

static void random_inputs(double *u, int quiet)
{
    int i;
    for (i = 0; i < NU; ++i) {
        const char *n = FN(plant_input_names)[i];
        u[i] = 0.0;
        if (quiet) continue;
        if (starts(n, "throttle_")) u[i] = urand(-0.2, 1.2);
        else if (starts(n, "tvc_")) u[i] = urand(-0.2, 0.2);
        else if (starts(n, "level_")) u[i] = chance(0.7) ? 0.0 : urand(0.0, 1.0);
        else if (starts(n, "suppress_")) u[i] = chance(0.3) ? 1.0 : 0.0;
        else if (starts(n, "F_ext")) u[i] = urand(-500.0, 500.0);
        else if (starts(n, "T_ext")) u[i] = urand(-50.0, 50.0);
        else if (starts(n, "g_N")) u[i] = urand(-3.0, 3.0);
        else u[i] = urand(-1e-2, 1e-2); /* extra hinge torques */
    }
}

/* random laws (free motion: no automatic suppression) */
static void random_settings(double *s, int free_motion)
{
    int i;
    FN(plant_default_settings)(s);
    s[M(PLANT_S_step)] = chance(0.8) ? 0.01 : urand(0.002, 0.03);
    for (i = 0; i < NS; ++i) {
        const char *n = FN(plant_setting_names)[i];
        if (starts(n, "auto_") && !starts(n, "auto_below") && !starts(n, "auto_above"))
            s[i] = !free_motion && chance(0.5) ? 1.0 : 0.0;
        else if (starts(n, "auto_below")) s[i] = 0.3;
        else if (starts(n, "auto_above")) s[i] = 0.6;
        else if (starts(n, "com_override_")) s[i] = chance(0.5) ? NAN : urand(0.0, 0.4);
        else if (starts(n, "restart_theta")) s[i] = urand(-0.05, 0.05);
        else if (starts(n, "restart_dtheta")) s[i] = urand(-0.5, 0.5);
        else if (starts(n, "ratio_")) s[i] = chance(0.5) ? NAN : urand(0.0, 0.5);
        else if (starts(n, "damping_law")) s[i] = chance(0.5) ? 1.0 : 0.0;
    }
}

/* heavy constant hinge damping on a random mode: a huge value must be refused with its
 * limit; then a value up to 3x the limit: accepted up to it, refused above */
static void stiff_damping(plant *pl, double *s)
{
    int i, rc;
    double lim;
    for (i = 0; i < NS; ++i)
        if (starts(FN(plant_setting_names)[i], "c_theta_") && chance(0.5)) break;
    if (i == NS) return;
    s[i] = 1e30;
    memcpy(&before, pl, sizeof before);
    rc = FN(plant_set_settings)(pl, s);
    after_call(pl, rc, "set_settings c_theta 1e30");
    lim = pl->limit;
    inv(INV_STIFF, rc == M(PLANT_ERR_SETTING) && pl->bad_index == i && lim > 0.0
                       && isfinite(lim), "huge c_theta", rc, total_steps);
    if (!(lim > 0.0 && isfinite(lim))) {
        s[i] = 0.0;
        return;
    }
    s[i] = chance(0.2) ? urand(1.0, 3.0) * lim : urand(0.0, 1.0) * lim;
    memcpy(&before, pl, sizeof before);
    rc = FN(plant_set_settings)(pl, s);
    after_call(pl, rc, "set_settings c_theta");
    inv(INV_STIFF, s[i] <= lim ? rc == 0 : rc == M(PLANT_ERR_SETTING), "c_theta near limit",
        rc, total_steps);
    if (rc != 0) s[i] = 0.0;
}

static void random_state(double *z, int spin)
{
    int i;
    FN(plant_default_state)(z);
    for (i = 0; i < NX; ++i) {
        const char *n = FN(plant_state_names)[i];
        if (starts(n, "theta_")) z[i] = urand(-0.3, 0.3);
        else if (starts(n, "dtheta_")) z[i] = urand(-1.0, 1.0);
        else if (starts(n, "omega_")) z[i] = spin ? urand(-0.5, 0.5) : urand(-0.1, 0.1);
        else if (starts(n, "v_")) z[i] = urand(-5.0, 5.0);
    }
    for (i = NX; i < NZ; ++i) z[i] *= chance(0.2) ? urand(0.0, 0.05) : urand(0.3, 1.0);
}

static int y_index(const char *name)
{
    int i;
    for (i = 0; i < NY; ++i)
        if (strcmp(FN(plant_output_names)[i], name) == 0) return i;
    return -1;
}

/* one call, checked: saved before, judged after */
static int judged(const plant *pl, int rc, const char *what)
{
    after_call(pl, rc, what);
    return rc;
}
#define CALL(pl, expr, what) (memcpy(&before, (pl), sizeof before), \
                              rc = judged((pl), (expr), (what)))

static void flight(plant *pl, int n_steps)
{
    double s[NS], u[NU], z[NZ], zgood[NZ], y[NY], g[NG > 0 ? NG : 1], dz[NZ], m_prev[NZ];
    double p[NP];
    int k, i, rc;
    random_settings(s, 0);
    random_state(z, 1);
    if (CALL(pl, FN(plant_init)(pl, urand(-10.0, 1000.0), z, s), "init") < 0) return;
    stiff_damping(pl, s);
    random_inputs(u, 0);
    CALL(pl, FN(plant_set_inputs)(pl, u), "set_inputs");
    FN(plant_get_state)(pl, zgood);
    for (i = 0; i < M(PLANT_N_TANKS); ++i) m_prev[i] = pl->m[i];
    for (k = 0; k < n_steps; ++k, ++total_steps) {
        const double r = urand(0.0, 1.0), t0 = pl->t;
        if (r < 0.70) {
            const double dt = chance(0.8) ? 0.01 : urand(1e-4, 0.05);
            if (CALL(pl, FN(plant_step)(pl, dt), "step") >= 0) {
                inv(INV_TIME, rc == 0 ? pl->t == t0 + dt : (pl->t > t0 && pl->t <= t0 + dt),
                    "step", rc, total_steps);
                for (i = 0; i < M(PLANT_N_TANKS); ++i) {
                    inv(INV_MASS, pl->m[i] >= 0.0 && pl->m[i] <= m_prev[i], "step", rc,
                        total_steps);
                    m_prev[i] = pl->m[i];
                }
                FN(plant_get_state)(pl, zgood);
            } else if (rc != M(PLANT_ERR_STIFF)) { /* a blow-up: back to a sane state */
                random_state(z, 0);
                for (i = NX; i < NZ; ++i) z[i] = fmin(z[i], pl->m[i - NX]);
                if (CALL(pl, FN(plant_set_state)(pl, pl->t, z), "set_state") == 0)
                    for (i = 0; i < M(PLANT_N_TANKS); ++i) m_prev[i] = pl->m[i];
            } else { /* the fill fell below what the damping setting allows: lift it */
                const int j = pl->bad_index;
                s[j] = starts(FN(plant_setting_names)[j], "ratio_") ? NAN : 0.0;
                CALL(pl, FN(plant_set_settings)(pl, s), "set_settings after ERR_STIFF");
            }
        } else if (r < 0.74) {
            const double dt = urand(1e-3, 0.1);
            if (CALL(pl, FN(plant_advance)(pl, dt), "advance") >= 0) {
                inv(INV_TIME, pl->t == t0 + dt, "advance", rc, total_steps);
                for (i = 0; i < M(PLANT_N_TANKS); ++i) {
                    inv(INV_MASS, pl->m[i] >= 0.0 && pl->m[i] <= m_prev[i], "advance", rc,
                        total_steps);
                    m_prev[i] = pl->m[i];
                }
            }
        } else if (r < 0.84) {
            random_inputs(u, chance(0.1));
            if (chance(0.1)) {
                i = (int)urand(0.0, NU);
                u[i] = chance(0.5) ? NAN : -INFINITY;
                CALL(pl, FN(plant_set_inputs)(pl, u), "set_inputs bad");
                inv(INV_CODE, rc == M(PLANT_ERR_INPUT) && pl->bad_index == i, "bad input", rc,
                    total_steps);
                u[i] = 0.0;
            } else {
                CALL(pl, FN(plant_set_inputs)(pl, u), "set_inputs");
            }
        } else if (r < 0.88) {
            if (CALL(pl, FN(plant_outputs)(pl, y), "outputs") == 0) {
                int ok = 1;
                for (i = 0; i < NY; ++i) ok &= isfinite(y[i]) != 0;
                inv(INV_FINITE, ok, "outputs", rc, total_steps);
            }
        } else if (r < 0.90) {
            if (CALL(pl, FN(plant_update)(pl), "update") == 0) {
                FN(plant_get_state)(pl, z);
                if (CALL(pl, FN(plant_derivatives)(pl, pl->t, z, dz), "derivatives") == 0) {
                    int ok = 1;
                    for (i = 0; i < NZ; ++i) ok &= isfinite(dz[i]) != 0;
                    inv(INV_FINITE, ok, "derivatives", rc, total_steps);
                }
            }
        } else if (r < 0.92) {
            if (CALL(pl, FN(plant_event_indicators)(pl, g), "event_indicators") == 0) {
                int ok = 1;
                for (i = 0; i < NG; ++i) ok &= isfinite(g[i]) != 0;
                inv(INV_FINITE, ok, "event_indicators", rc, total_steps);
            }
        } else if (r < 0.93) {
            random_settings(s, 0);
            CALL(pl, FN(plant_set_settings)(pl, s), "set_settings");
            if (chance(0.3)) stiff_damping(pl, s);
        } else { /* faults */
            const int f = (int)urand(0.0, 7.0);
            if (f == 0) {
                CALL(pl, FN(plant_step)(pl, chance(0.5) ? 1e-320 : 1e-13), "tiny step");
                inv(INV_CODE, rc == M(PLANT_ERR_STEP), "tiny step", rc, total_steps);
            } else if (f == 1) {
                s[M(PLANT_S_angle_bound)] = -1.0;
                CALL(pl, FN(plant_set_settings)(pl, s), "bad setting");
                inv(INV_CODE, rc == M(PLANT_ERR_SETTING), "bad setting", rc, total_steps);
                s[M(PLANT_S_angle_bound)] = 0.26;
            } else if (f == 2) {
                memcpy(p, FN(nominal_params), sizeof p);
                p[0] = chance(0.5) ? -p[0] : NAN; /* m_dry */
                CALL(pl, FN(plant_set_params)(pl, p), "bad params");
                inv(INV_CODE, rc == (isnan(p[0]) ? M(PLANT_ERR_INPUT) : M(PLANT_ERR_PARAM))
                                  && pl->bad_index == 0, "bad params", rc, total_steps);
            } else if (f == 3) {
                FN(plant_get_state)(pl, z);
                i = (int)urand(0.0, NZ);
                z[i] = NAN;
                CALL(pl, FN(plant_set_state)(pl, pl->t, z), "NaN state");
                inv(INV_CODE, rc == M(PLANT_ERR_STATE) && pl->bad_index == i, "NaN state", rc,
                    total_steps);
            } else if (f == 4) { /* huge rates: accepted; what follows fails or stays finite */
                FN(plant_get_state)(pl, z);
                i = 10 + (int)urand(0.0, 3.0);
                z[i] = (chance(0.5) ? 1.0 : -1.0) * pow(10.0, urand(2.0, 160.0));
                CALL(pl, FN(plant_set_state)(pl, pl->t, z), "huge rate");
                CALL(pl, FN(plant_outputs)(pl, y), "outputs after huge rate");
                CALL(pl, FN(plant_step)(pl, 0.01), "step after huge rate");
                CALL(pl, FN(plant_set_state)(pl, pl->t, zgood), "back");
            } else if (f == 5) { /* a pendulum near its chart's singularity */
                FN(plant_get_state)(pl, z);
                if (NMODE > 0) {
                    z[14 + 2 * (int)urand(0.0, NMODE)] = urand(-1.0, 1.0) > 0 ? 1.5707963
                                                                               : -1.5707963;
                    CALL(pl, FN(plant_set_state)(pl, pl->t, z), "theta_z 90 deg");
                    inv(INV_CODE, rc == 0, "set_state at 90 deg re-bases", rc, total_steps);
                    CALL(pl, FN(plant_step)(pl, 0.01), "step after 90 deg");
                }
            } else {
                FN(plant_get_state)(pl, z);
                z[3] = z[4] = z[5] = z[6] = 0.0;
                CALL(pl, FN(plant_set_state)(pl, pl->t, z), "zero quaternion");
                inv(INV_CODE, rc == M(PLANT_ERR_ATTITUDE), "zero quaternion", rc, total_steps);
            }
            for (i = 0; i < M(PLANT_N_TANKS); ++i) m_prev[i] = pl->m[i];
        }
    }
}

/* free motion: no thrust, gravity or loads, hinge damping >= 0 */
static double worst_dp, worst_dh, worst_de;

static void free_motion(plant *pl, int n_steps)
{
    static const char *const P[3] = {"p_N_x", "p_N_y", "p_N_z"};
    static const char *const H[3] = {"H_N_x", "H_N_y", "H_N_z"};
    double s[NS], u[NU] = {0.0}, z[NZ], y[NY], p0[3], h0[3], e0, sp, sh;
    int k, c, rc, ie = y_index("KE"), ip[3], ih[3];
    for (c = 0; c < 3; ++c) {
        ip[c] = y_index(P[c]);
        ih[c] = y_index(H[c]);
        if (ip[c] < 0 || ih[c] < 0) return;
    }
    random_settings(s, 1);
    s[M(PLANT_S_step)] = 0.01;
    random_state(z, 1);
    for (k = NX; k < NZ; ++k) z[k] = fmax(z[k], 1e-3 * z[k] + 1.0);  /* no empty tank */
    FN(plant_default_state)(y);  /* loads within capacity */
    for (k = NX; k < NZ; ++k) z[k] = fmin(z[k], fmax(y[k], 0.0));
    if (CALL(pl, FN(plant_init)(pl, 0.0, z, s), "init free") < 0) return;
    stiff_damping(pl, s);
    CALL(pl, FN(plant_set_inputs)(pl, u), "set_inputs free");
    if (CALL(pl, FN(plant_outputs)(pl, y), "outputs free") < 0) return;
    e0 = y[ie];
    for (c = 0; c < 3; ++c) {
        p0[c] = y[ip[c]];
        h0[c] = y[ih[c]];
    }
    sp = sqrt(2.0 * y[y_index("m_total")] * e0) + 1e-9;  /* momentum and angular momentum scales */
    sh = sqrt(p0[0] * p0[0] + p0[1] * p0[1] + p0[2] * p0[2]);
    sh = sqrt(h0[0] * h0[0] + h0[1] * h0[1] + h0[2] * h0[2]) + 1e-9;
    for (k = 0; k < n_steps; ++k, ++total_steps) {
        double dp = 0.0, dh = 0.0, de;
        if (CALL(pl, FN(plant_step)(pl, 0.01), "step free") < 0) return;
        if (CALL(pl, FN(plant_outputs)(pl, y), "outputs free") < 0) return;
        for (c = 0; c < 3; ++c) {
            dp = fmax(dp, fabs(y[ip[c]] - p0[c]) / sp);
            dh = fmax(dh, fabs(y[ih[c]] - h0[c]) / fmax(sh, 1e-3 * sp));
        }
        de = (y[ie] - e0) / (e0 + 1e-9);
        worst_dp = fmax(worst_dp, dp);
        worst_dh = fmax(worst_dh, dh);
        worst_de = fmax(worst_de, de);
        inv(INV_MOMENTUM, dp <= 1e-6 && dh <= 1e-6, "p_N, H_N", 0, total_steps);
        inv(INV_ENERGY, de <= 1e-6, "KE", 0, total_steps);
    }
}

int main(int argc, char **argv)
{
    static plant pl;
    const long steps = argc > 1 ? atol(argv[1]) : 100000;
    const unsigned long long seed = argc > 2 ? strtoull(argv[2], NULL, 10) : 1ULL;
    int w, fails = 0;
    rng = seed * 2685821657736338717ULL + 88172645463325252ULL;
    printf("seed %llu\n", seed);
    while (total_steps < steps) {
        if (chance(0.25)) free_motion(&pl, 100 + (int)urand(0.0, 200.0));
        else flight(&pl, 200 + (int)urand(0.0, 1800.0));
    }
    for (w = 0; w < N_INV; ++w) {
        printf("%s %s: %ld checks, %ld failures\n", n_fail[w] ? "FAIL" : "ok", INV_NAME[w],
               n_check[w], n_fail[w]);
        fails += n_fail[w] != 0;
    }
    printf("codes returned:");
    for (w = 0; w < 12; ++w) printf(" %d: %ld", w > 1 ? -w : w, n_code[w]);
    printf("\n");
    printf("steps %ld; free motion, worst relative drift: momentum %.3g, angular momentum "
           "%.3g, kinetic energy %+.3g\n", total_steps, worst_dp, worst_dh, worst_de);
    return fails;
}
