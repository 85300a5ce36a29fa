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

/* Steps until a flag is due. k counts the steps (sampling); events (time, kind, index): kind
 * 0 release and 1 suppression of law tank `index` at the step start, 2 flame-out of
 * propulsor `index`, 3 and 4 a switch of mode `index` to chart 0 and 1 at the step start. stop(t) > 0: stop, < 0: an exception in the callback. */
int sl_run(sl_plant *pl, double t_end, double h, double t_break, int sample_every, long *k,
           int (*stop)(double), double *ev_t, int *ev_kind, int *ev_index, int ev_cap,
           int *ev_n)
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
        if (stop != 0) { /* the scenario's stop condition, at every step */
            rc = stop(pl->t);
            if (rc < 0) return SL_ERR_CALLBACK;
            if (rc > 0) flags |= SL_STOP;
        }
        if (flags) return flags;
    }
}
