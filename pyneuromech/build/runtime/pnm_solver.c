/*
 * pyneuromech FMI 2.0 runtime: fixed-step RK4 between communication points.
 *
 * A communication step h is split into n = ceil(h / h_int) sub-steps.  When h is an
 * integer multiple of h_int (the normal case of a fixed communication step), the
 * sub-steps are exactly h_int and time is grid_origin + steps * h_int from an integer
 * counter, so no floating-point error accumulates over a long run.  Otherwise the step
 * uses n equal sub-steps of h / n and the grid restarts at the new communication point.
 */
#include <math.h>
#include <string.h>

#include "pnm_runtime.h"

static fmi2Status model_failed(PnmInstance *inst, const char *what, double t)
{
    pnm_log_error(inst, "Evaluation of the model %s failed at t = %.17g.", what, t);
    return fmi2Error;
}

/* index of the first non-finite entry, or -1 */
static int first_nonfinite(const double *v, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        if (!isfinite(v[i])) {
            return i;
        }
    }
    return -1;
}

const double *pnm_inputs_at(PnmInstance *inst, double tau)
{
    PnmState *s = &inst->s;
#if PNM_NU > 0
    if (s->interpolating) {
        double *us = inst->work.us;
        int i, k;
        for (i = 0; i < PNM_NU; i++) {
            /* Horner: u + tau (du1 + tau/2 (du2 + tau/3 du3)) */
            double acc = 0.0;
            for (k = PNM_MAX_INPUT_ORDER; k >= 1; k--) {
                acc = s->du[k - 1][i] + tau / (double)(k + 1) * acc;
            }
            us[i] = s->u[i] + tau * acc;
        }
        return us;
    }
#endif
    (void)tau;
    return s->u;
}

fmi2Status pnm_output_rates(PnmInstance *inst)
{
    PnmState *s = &inst->s;
#if PNM_NY > 0
    {
        PnmWork *w = &inst->work;
        const double tau = s->out_tau;
        const double *u = pnm_inputs_at(inst, tau);
        int i, k, bad;
        for (i = 0; i < PNM_NU; i++) {
            /* d/dtau of the Taylor polynomial: du1 + tau (du2 + tau/2 du3) */
            double acc = 0.0;
            for (k = PNM_MAX_INPUT_ORDER; k >= 1; k--) {
                acc = s->du[k - 1][i] + tau / (double)k * acc;
            }
            w->dus[i] = s->interpolating ? acc : 0.0;
        }
        if (pnm_eval_rate(s->time, s->x, u, s->p, w->dus, w->dy, w) != 0) {
            return model_failed(inst, "output derivatives", s->time);
        }
        bad = first_nonfinite(w->dy, PNM_NY);
        if (bad >= 0) {
            pnm_log_error(inst, "The derivative of the output \"%s\" is %g at t = %.17g.",
                          pnm_variable_names[PNM_VR_Y + (unsigned)bad], w->dy[bad], s->time);
            return fmi2Error;
        }
    }
#endif
    (void)s;
    return fmi2OK;
}

fmi2Status pnm_update_initial(PnmInstance *inst)
{
    PnmState *s = &inst->s;
    if (s->initial_valid) {
        return fmi2OK;
    }
#if PNM_NX > 0
    {
        double x0[PNM_ARR(PNM_NX)];
        int i;
        if (pnm_eval_init(s->p, x0, &inst->work) != 0) {
            return model_failed(inst, "start values (f_init)", s->time);
        }
        for (i = 0; i < PNM_NX; i++) {
            if (!pnm_x_exact[i]) {
                s->x[i] = x0[i];
            }
        }
    }
#endif
    s->initial_valid = 1;
    s->outputs_valid = 0;
    s->derivatives_valid = 0;
    return fmi2OK;
}

fmi2Status pnm_update_outputs(PnmInstance *inst)
{
    PnmState *s = &inst->s;
    if (s->outputs_valid) {
        return fmi2OK;
    }
#if PNM_NY + PNM_NL > 0
    {
        int bad;
        if (pnm_eval_out(s->time, s->x, pnm_inputs_at(inst, s->out_tau), s->p, s->y, &inst->work) != 0) {
            return model_failed(inst, "outputs (f_out)", s->time);
        }
        bad = first_nonfinite(s->y, PNM_NY + PNM_NL);
        if (bad >= 0) {
            pnm_log_error(inst, "The %s \"%s\" is %g at t = %.17g.", bad < PNM_NY ? "output" : "local",
                          pnm_variable_names[PNM_VR_Y + (unsigned)bad], s->y[bad], s->time);
            return fmi2Error;
        }
    }
#endif
    s->outputs_valid = 1;
    return fmi2OK;
}

fmi2Status pnm_update_derivatives(PnmInstance *inst)
{
    PnmState *s = &inst->s;
    if (s->derivatives_valid) {
        return fmi2OK;
    }
#if PNM_NX > 0
    if (pnm_eval_ode(s->time, s->x, pnm_inputs_at(inst, s->out_tau), s->p, s->dx, &inst->work) != 0) {
        return model_failed(inst, "derivatives (f_ode)", s->time);
    }
#endif
    s->derivatives_valid = 1;
    return fmi2OK;
}

#if PNM_NX > 0
/* one RK4 step of size hs from s->x (in place), tau seconds after the communication point t
 * (the inputs at each stage's time: pnm_inputs_at; the model at t + tau + its stage offset);
 * returns 0 on success */
static int rk4(PnmInstance *inst, double t, double hs, double tau)
{
    PnmState *s = &inst->s;
    PnmWork *w = &inst->work;
    const double *u;
    int i;

    u = pnm_inputs_at(inst, tau);
    if (pnm_eval_ode(t + tau, s->x, u, s->p, w->k1, w) != 0) return 1;
    for (i = 0; i < PNM_NX; i++) w->xs[i] = s->x[i] + 0.5 * hs * w->k1[i];
    u = pnm_inputs_at(inst, tau + 0.5 * hs);
    if (pnm_eval_ode(t + tau + 0.5 * hs, w->xs, u, s->p, w->k2, w) != 0) return 1;
    for (i = 0; i < PNM_NX; i++) w->xs[i] = s->x[i] + 0.5 * hs * w->k2[i];
    if (pnm_eval_ode(t + tau + 0.5 * hs, w->xs, u, s->p, w->k3, w) != 0) return 1;
    for (i = 0; i < PNM_NX; i++) w->xs[i] = s->x[i] + hs * w->k3[i];
    u = pnm_inputs_at(inst, tau + hs);
    if (pnm_eval_ode(t + tau + hs, w->xs, u, s->p, w->k4, w) != 0) return 1;
    for (i = 0; i < PNM_NX; i++) {
        s->x[i] += hs / 6.0 * (w->k1[i] + 2.0 * w->k2[i] + 2.0 * w->k3[i] + w->k4[i]);
    }
    return 0;
}
#endif

fmi2Status pnm_do_step(PnmInstance *inst, double t, double h)
{
    PnmState *s = &inst->s;
    double ratio = h / s->h_int;
    double nd = ceil(ratio - 1e-9 * ratio);
    unsigned long long n, i;
    int on_grid;
    double hs;

    if (!(nd < 1e15)) {
        pnm_log_error(inst, "The communication step size h = %g needs too many internal steps of %g s.", h, s->h_int);
        return fmi2Error;
    }
    n = nd < 1.0 ? 1u : (unsigned long long)nd;
    on_grid = fabs((double)n * s->h_int - h) <= 1e-9 * h;
    hs = on_grid ? s->h_int : h / (double)n;

    if (!on_grid) {
        /* restart the grid at the current communication point */
        s->grid_origin = t;
        s->steps = 0;
    }

    s->outputs_valid = 0;
    s->derivatives_valid = 0;
    s->out_tau = 0.0; /* until the step is done: a failed one leaves its getters at the set inputs */
    for (i = 0; i < n; i++) {
#if PNM_NX > 0
        int bad;
        double t_sub = on_grid ? s->grid_origin + (double)(s->steps + 1) * s->h_int : t + (double)(i + 1) * hs;
        if (rk4(inst, t, hs, (double)i * hs) != 0) {
            s->phase = PNM_ERROR;
            return model_failed(inst, "derivatives (f_ode)", t_sub);
        }
        bad = first_nonfinite(s->x, PNM_NX);
        if (bad >= 0) {
            s->phase = PNM_ERROR;
            pnm_log_error(inst, "The state \"%s\" became %g in the internal step ending at t = %.17g "
                          "(communication step from t = %.17g, h = %g, internal step %g).",
                          pnm_variable_names[PNM_VR_X + (unsigned)bad], s->x[bad], t_sub, t, h, hs);
            return fmi2Error;
        }
#endif
        s->steps++;
    }
#if PNM_NX == 0
    (void)hs; /* nothing to integrate */
#endif

    s->time = on_grid ? s->grid_origin + (double)s->steps * s->h_int : t + h;
    if (!on_grid) {
        s->grid_origin = s->time;
        s->steps = 0;
    }
    /* the outputs at the step's end, of the inputs as interpolated there (their set values
     * unless input derivatives were set) */
    s->out_tau = h;
    if (pnm_update_outputs(inst) != fmi2OK) {
        s->phase = PNM_ERROR;
        return fmi2Error;
    }
    s->last_successful_time = s->time;
    return fmi2OK;
}
