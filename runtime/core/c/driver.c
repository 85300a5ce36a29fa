/* The runtime's scheduling around a generated plant (engine "c"): plant steps of length h until
 * t_end, a break time (the GNC's next update, a suppression window's edge), samples every
 * sample_every steps and the scenario's stop condition, with the suppression and flame-out
 * events of every step. The step itself is the plant's (generated/<name>/<name>_plant.c): this
 * file holds no physics. Compiled with -DSL_MODEL=<name> -DSL_HEADER="<name>_plant.h".
 */
#include <math.h>

#include SL_HEADER

#define SL_CAT2(a, b) a##_##b
#define SL_CAT(a, b) SL_CAT2(a, b)
#define SL_FN(f) SL_CAT(SL_MODEL, f)

typedef SL_FN(plant) sl_plant;

/* sl_run return flags (>= 0); errors are the plant's (< 0) or SL_ERR_CALLBACK */
#define SL_RECORD 1  /* a sample is due */
#define SL_BREAK 2   /* t reached t_break (before the next step) */
#define SL_DONE 8    /* t reached t_end */
#define SL_EVENTS 16 /* the event buffer is nearly full */
#define SL_STOP 32   /* the stop condition holds after this step */
#define SL_ERR_CALLBACK (-100)

/* for ctypes: the instance's size and three of its fields */
long sl_plant_size(void) { return (long)sizeof(sl_plant); }
int sl_bad_index(const sl_plant *pl) { return pl->bad_index; }
double sl_limit(const sl_plant *pl) { return pl->limit; }
double sl_time(const sl_plant *pl) { return pl->t; }

/* --- built-in environments and stop conditions ----------------------------------------------
 * The C forms of Python environment hooks and stop conditions that declare one (attribute
 * `c_environment` / `c_stop`, runtime/core/plantloop.py): the plant calls an environment at
 * every integration stage, so a Python one costs a callback per stage. Each reads its
 * parameters from `user` (an array of doubles, the order documented here) and adds to ext the
 * same sums, in the same order, as its Python form. */

/* point-mass gravity about a centre: p = {mu [m3/s2], c_N[3] [m]};
 * g_N = -mu d / |d|^3 with d = r_SN_N - c_N (the F_S origin) */
int sl_env_point_mass(void *user, double t, const double *x, double *ext)
{
    const double *p = (const double *)user;
    const double d0 = x[0] - p[1], d1 = x[1] - p[2], d2 = x[2] - p[3];
    const double rr = d0 * d0 + d1 * d1 + d2 * d2;
    const double r3 = pow(rr, 1.5);
    (void)t;
    if (!(rr > 0.0)) return 1;
    ext[6] += -p[0] * d0 / r3; /* the Python form's order: (-mu r) / |r|^3 */
    ext[7] += -p[0] * d1 / r3;
    ext[8] += -p[0] * d2 / r3;
    return 0;
}

/* US 1976 standard atmosphere up to 47 km, exponential above: density [kg/m3] at altitude h
 * [m] (h < 0: sea level); the layers of scenarios/gnc/callisto.py:atmosphere */
static double us76_density(double h)
{
    static const double layer[4][4] = {{0.0, 288.15, -0.0065, 101325.0},
                                       {11000.0, 216.65, 0.0, 22632.06},
                                       {20000.0, 216.65, 0.001, 5474.889},
                                       {32000.0, 228.65, 0.0028, 868.0187}};
    const double r_air = 287.053, g0 = 9.80665;
    double temp, pres, dh;
    int i = 3;
    if (h < 0.0) h = 0.0;
    if (h >= 47000.0) return 1.4275e-3 * exp(-(h - 47000.0) / 7200.0);
    while (i > 0 && h < layer[i][0]) --i;
    dh = h - layer[i][0];
    if (layer[i][2] == 0.0) {
        temp = layer[i][1];
        pres = layer[i][3] * exp(-g0 * dh / (r_air * temp));
    } else {
        temp = layer[i][1] + layer[i][2] * dh;
        pres = layer[i][3] * pow(temp / layer[i][1], -g0 / (r_air * layer[i][2]));
    }
    return pres / (r_air * temp);
}

/* a slender body in the US 1976 atmosphere over a spherical Earth, x_N up from the pad:
 * p = {mu, R, aero (0/1), cda_nose, cda_base, cna_nose, cna_base, xcp_nose, xcp_base};
 * gravity -mu d/|d|^3, d = r_SN_N + (R, 0, 0); axial and normal force at the centre of
 * pressure x_cp on x_S, coefficients blended between nose-first and engine-first
 * (scenarios/gnc/callisto.py:Aero.force_torque, the same formulas) */
int sl_env_slender_aero(void *user, double t, const double *x, double *ext)
{
    const double *p = (const double *)user;
    const double d0 = x[0] + p[1], d1 = x[1], d2 = x[2];
    const double d = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
    const double k = -p[0] / (d * d * d);
    double u, v, w, speed, wn, cda, cna, xcp, vc, wc, q, rho, fy, fz;
    (void)t;
    if (!(d > 0.0)) return 1;
    ext[6] += k * d0;
    ext[7] += k * d1;
    ext[8] += k * d2;
    if (p[2] == 0.0) return 0;
    rho = us76_density(x[0]);
    u = x[7];
    v = x[8];
    w = x[9];
    speed = sqrt(u * u + v * v + w * w);
    if (speed < 1e-9 || rho <= 0.0) return 0;
    wn = 0.5 * (1.0 + u / speed);
    cda = wn * p[3] + (1.0 - wn) * p[4];
    cna = wn * p[5] + (1.0 - wn) * p[6];
    xcp = wn * p[7] + (1.0 - wn) * p[8];
    vc = v + x[12] * xcp;
    wc = w - x[11] * xcp;
    q = 0.5 * rho * speed;
    fy = -q * cna * vc;
    fz = -q * cna * wc;
    ext[0] += -q * cda * u;
    ext[1] += fy;
    ext[2] += fz;
    ext[4] += -xcp * fz;
    ext[5] += xcp * fy;
    return 0;
}

/* built-in stop conditions, checked after every step: kind 1: |r_SN_N| <= p[0] (a sphere
 * reached); kind 2: t > p[0] and x_N of r_SN_N <= p[1] while v_N's x component < 0 (a
 * plane reached descending; v_N = C_NS(q_SN) v_SN_S, q scalar first) */
static int builtin_stop(int kind, const double *p, double t, const double *x)
{
    if (kind == 1) return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) <= p[0];
    if (kind == 2) {
        /* first row of C_NS (runtime/core/frames.py: q normalised, the same terms) */
        const double n = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
        const double q0 = x[3] / n, q1 = x[4] / n, q2 = x[5] / n, q3 = x[6] / n;
        const double vx = (1.0 - 2.0 * (q2 * q2 + q3 * q3)) * x[7]
                          + 2.0 * (q1 * q2 - q0 * q3) * x[8] + 2.0 * (q1 * q3 + q0 * q2) * x[9];
        return t > p[0] && x[0] <= p[1] && vx < 0.0;
    }
    return 0;
}

/* Steps until a flag is due. k counts the steps (sampling); events (time, kind, index): kind
 * 0 release and 1 suppression of law tank `index` at the step start, 2 flame-out of
 * propulsor `index`, 3 and 4 a switch of mode `index` to chart 0 and 1 at the step start.
 * stop(t) > 0: stop, < 0: an exception in the callback;
 * stop_kind > 0: the built-in stop condition of that kind (builtin_stop, parameters stop_p)
 * instead of the callback. */
int sl_run(sl_plant *pl, double t_end, double h, double t_break, int sample_every, long *k,
           int (*stop)(double), int stop_kind, const double *stop_p, double *ev_t,
           int *ev_kind, int *ev_index, int ev_cap, int *ev_n)
{
    const double t_done = t_end - 1e-12 * fmax(1.0, fabs(t_end));
    const int n_lt = (int)(sizeof pl->suppressed / sizeof pl->suppressed[0]);
    const int n_pr = (int)(sizeof pl->flameout / sizeof pl->flameout[0]);
    const int n_m = (int)(sizeof pl->chart / sizeof pl->chart[0]);
    int sup[sizeof pl->suppressed / sizeof pl->suppressed[0]];
    int fl[sizeof pl->flameout / sizeof pl->flameout[0]];
    int ch[sizeof pl->chart / sizeof pl->chart[0]];
    for (;;) {
        int flags = 0, rc, i;
        double t0;
        if (!(pl->t < t_done)) return SL_DONE;
        if (pl->t >= t_break) return SL_BREAK;
        if (*ev_n + n_lt + n_pr + n_m > ev_cap) return SL_EVENTS;
        for (i = 0; i < n_lt; ++i) sup[i] = pl->suppressed[i];
        for (i = 0; i < n_pr; ++i) fl[i] = pl->flameout[i];
        for (i = 0; i < n_m; ++i) ch[i] = pl->chart[i];
        t0 = pl->t;
        rc = SL_FN(plant_step)(pl, fmin(h, t_end - pl->t));
        if (rc < 0) return rc;
        for (i = 0; i < n_pr; ++i)
            if (pl->flameout[i] && !fl[i]) {
                ev_t[*ev_n] = pl->flameout_t[i];
                ev_kind[*ev_n] = 2;
                ev_index[(*ev_n)++] = i;
            }
        for (i = 0; i < n_lt; ++i)
            if (pl->suppressed[i] != sup[i]) {
                ev_t[*ev_n] = t0;
                ev_kind[*ev_n] = pl->suppressed[i] ? 1 : 0;
                ev_index[(*ev_n)++] = i;
            }
        for (i = 0; i < n_m; ++i)  /* after the suppression events, as the Python laws */
            if (pl->chart[i] != ch[i]) {
                ev_t[*ev_n] = t0;
                ev_kind[*ev_n] = 3 + pl->chart[i];
                ev_index[(*ev_n)++] = i;
            }
        ++*k;
        if (*k % sample_every == 0 || pl->t >= t_end - 1e-12) flags |= SL_RECORD;
        if (stop_kind > 0) {
            if (builtin_stop(stop_kind, stop_p, pl->t, pl->x)) flags |= SL_STOP;
        } else if (stop != 0) { /* the scenario's stop condition, at every step */
            rc = stop(pl->t);
            if (rc < 0) return SL_ERR_CALLBACK;
            if (rc > 0) flags |= SL_STOP;
        }
        if (flags) return flags;
    }
}
