/* pnm_master.c: the inner loop of pyneuromech.cosim.CoupledPress.run in C.
 *
 * The same FMI calls, in the same order, with the same values as the Python loop (the
 * Gauss-Seidel step muscles -> finger -> button with the end-of-step prediction of the
 * muscles' inputs, the finger's inputs interpolated within the step when it takes their
 * derivatives, and the trapezoid means of the forces, docs/DESIGN.md section 6): every
 * value is computed by the same IEEE double operations in the same order (compiled with
 * -ffp-contract=off, so no fused multiply-add), so the results are bit-identical to the
 * Python loop; what goes is the interpreter's overhead per call.
 *
 * The four FMUs are instances fmpy created; their fmi2SetReal / fmi2DoStep / fmi2GetReal
 * and value-reference and value buffers come from the caller (pyneuromech.fmi.Port). On a
 * failed call the loop stops and reports the step, the FMU and the call; the caller words
 * the error from the buffers, which hold the values of that moment. An FMI 3.0 button comes
 * in through the pnm3_* adapters below, with the same signatures.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#define PNM_EXPORT __attribute__((visibility("default")))

typedef int (*pnm_set_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*pnm_step_fn)(void *, double, double, int);
typedef int (*pnm_get_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*pnm_get_int_fn)(void *, const unsigned int *, size_t, int *);
typedef int (*pnm_set_der_fn)(void *, const unsigned int *, size_t, const int *, const double *);

/* One FMU instance with its input and output ports; n_typed > 0: also that many Integer or
 * Boolean outputs (a button's x_b), read after the Real ones with get_typed and stored as
 * doubles after them in out_val (a Boolean as 1.0 or 0.0). */
typedef struct {
    void *component;
    pnm_set_fn set;
    pnm_step_fn step;
    pnm_get_fn get;
    const unsigned int *in_vr;
    size_t n_in;
    double *in_val;
    const unsigned int *out_vr;
    size_t n_out;
    double *out_val;
    pnm_get_int_fn get_typed;
    const unsigned int *typed_vr;
    size_t n_typed;
    int *typed_val;
    int typed_boolean;
    /* in_a != NULL: the inputs go to the FMU as in_a[i] * value + in_b[i] (a button in other
     * units, e.g. mm); out_a != NULL: the Real outputs come back as out_a[i] * value + out_b[i] */
    const double *in_a, *in_b, *out_a, *out_b;
    /* set_der != NULL (the finger, when it interpolates its inputs): after its inputs, n_der
     * input derivatives der_val of orders der_order with fmi2SetRealInputDerivatives */
    pnm_set_der_fn set_der;
    const unsigned int *der_vr;
    const int *der_order;
    double *der_val;
    size_t n_der;
} pnm_fmu;

/* ---- FMI 3.0 instances behind the FMI 2.0 signatures above ------------------------------
 *
 * A button exported as FMI 3.0 (fmi3SetFloat64 / fmi3DoStep / fmi3GetFloat64, and
 * fmi3GetInt32 / fmi3GetBoolean for a typed x_b) enters the loop through these adapters:
 * their `component` is a pnm_fmi3 holding the instance and its functions, so the loop,
 * and the Python loop that calls the same adapters through ctypes, make one kind of call.
 * The adapters pass every value through unchanged (bit-identical to calling FMI 3 directly).
 * fmi3Boolean is C99's bool (one byte): pnm3_get_boolean widens it to the loop's int.
 */
typedef int (*pnm3_set_fn)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*pnm3_get_fn)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*pnm3_get_int_fn)(void *, const unsigned int *, size_t, int *, size_t);
typedef int (*pnm3_get_bool_fn)(void *, const unsigned int *, size_t, _Bool *, size_t);
typedef int (*pnm3_step_fn)(void *, double, double, _Bool, _Bool *, _Bool *, _Bool *, double *);

typedef struct {
    void *instance;
    pnm3_set_fn set;
    pnm3_step_fn step;
    pnm3_get_fn get;
    pnm3_get_int_fn get_int;
    pnm3_get_bool_fn get_bool;
    /* set by pnm3_do_step: the FMU asked to end the simulation (terminateSimulation), or
     * returned early; last_time is its lastSuccessfulTime */
    int terminated;
    double last_time;
} pnm_fmi3;

#define PNM3_BOOL_CHUNK 16

PNM_EXPORT int pnm3_set_real(void *c, const unsigned int *vr, size_t n, const double *v)
{
    pnm_fmi3 *f = (pnm_fmi3 *)c;
    return f->set(f->instance, vr, n, v, n);
}

PNM_EXPORT int pnm3_get_real(void *c, const unsigned int *vr, size_t n, double *v)
{
    pnm_fmi3 *f = (pnm_fmi3 *)c;
    return f->get(f->instance, vr, n, v, n);
}

PNM_EXPORT int pnm3_get_integer(void *c, const unsigned int *vr, size_t n, int *v)
{
    pnm_fmi3 *f = (pnm_fmi3 *)c;
    return f->get_int(f->instance, vr, n, v, n);
}

/* fmi3GetBoolean into the loop's ints, PNM3_BOOL_CHUNK values per call. */
static int widened_booleans(pnm3_get_bool_fn get_bool, void *instance, const unsigned int *vr, size_t n, int *v)
{
    _Bool b[PNM3_BOOL_CHUNK];
    size_t i, j, m;
    int st, worst = 0;
    for (i = 0; i < n; i += m) {
        m = n - i < PNM3_BOOL_CHUNK ? n - i : PNM3_BOOL_CHUNK;
        st = get_bool(instance, vr + i, m, b, m);
        if (st > worst) worst = st;
        if (st > 1) return st;
        for (j = 0; j < m; j++) v[i + j] = b[j] ? 1 : 0;
    }
    return worst;
}

PNM_EXPORT int pnm3_get_boolean(void *c, const unsigned int *vr, size_t n, int *v)
{
    pnm_fmi3 *f = (pnm_fmi3 *)c;
    return widened_booleans(f->get_bool, f->instance, vr, n, v);
}

/* fmi3DoStep without event mode or early return (the master instantiates with both off);
 * an FMU that still asks to terminate, or returns early, fails the step (status 3). */
PNM_EXPORT int pnm3_do_step(void *c, double t, double h, int no_set_prior)
{
    pnm_fmi3 *f = (pnm_fmi3 *)c;
    _Bool event = 0, terminate = 0, early = 0;
    double last = t;
    int st = f->step(f->instance, t, h, no_set_prior != 0, &event, &terminate, &early, &last);
    f->last_time = last;
    if (st <= 1 && (terminate || early)) {
        f->terminated = terminate ? 1 : 2;
        return 3;
    }
    return st;
}

/* ---- Model Exchange instances (FMI 2.0 or 3.0) as co-simulation slaves ---------------------
 *
 * A button exported for Model Exchange only (no solver of its own) is stepped by these
 * adapters: pnm_me_do_step integrates it from t to t + h with the classical fixed-step RK4
 * of this project's co-simulation runtime (pnm_solver.c: sub-steps of h_int, the inputs held
 * over the step or, given their first derivatives (pnm_me_set_input_derivatives), set at every
 * RK4 stage as the runtime's fmi2SetRealInputDerivatives interpolates them; the same
 * arithmetic), calls fmi2CompletedIntegratorStep after every
 * accepted step, and handles events the FMI 2.0 way: a state event when an event indicator
 * changes sign over a sub-step, a time event at nextEventTime (the sub-step is cut there),
 * and a step event when the FMU asks for one. A state event is located (locate != 0): the
 * sub-step is bisected, each trial one RK4 step from the sub-step's start, to the first time
 * at which an indicator has changed sign, within PNM_ME_EVENT_TOL; the step is accepted
 * there, the event handled, and the rest of the sub-step integrated (which may hold another
 * event). With locate == 0 the event is taken at the sub-step's end, up to h_int late. Each
 * event is fmi2EnterEventMode, fmi2NewDiscreteStates until no new discrete states are
 * needed, fmi2EnterContinuousTimeMode. Set and get pass through unchanged, so the C loop and
 * the Python loop (through ctypes) make one kind of call. The caller owns every buffer.
 *
 * An FMI 3.0 instance (fmi3 != 0) goes through the same steps with its own functions: those
 * whose signatures differ (the getters and setters' nValues, fmi3Boolean's one byte,
 * fmi3UpdateDiscreteStates' separate out-arguments for fmi2EventInfo) sit in the unions
 * below and are called through me_* helpers; the others (fmi3SetTime,
 * fmi3GetContinuousStates, fmi3GetContinuousStateDerivatives, fmi3GetEventIndicators,
 * fmi3SetContinuousStates, fmi3EnterEventMode, fmi3EnterContinuousTimeMode) have the FMI 2.0
 * signatures. Same operations in the same order: an FMU exported both ways presses alike. */

typedef struct {
    int new_discrete_states_needed, terminate_simulation, nominals_changed, values_changed,
        next_event_time_defined;
    double next_event_time;
} pnm_event_info; /* fmi2EventInfo (fmi2Boolean is int) */

typedef int (*pnm_me_time_fn)(void *, double);
typedef int (*pnm_me_vec_fn)(void *, double *, size_t);
typedef int (*pnm_me_set_vec_fn)(void *, const double *, size_t);
typedef int (*pnm_me_completed_fn)(void *, int, int *, int *);
typedef int (*pnm_me_mode_fn)(void *);
typedef int (*pnm_me_discrete_fn)(void *, pnm_event_info *);
typedef int (*pnm3_completed_fn)(void *, _Bool, _Bool *, _Bool *);
typedef int (*pnm3_update_fn)(void *, _Bool *, _Bool *, _Bool *, _Bool *, _Bool *, double *);

/* Which call failed (pnm_me.failed_call), as cosim/fmi word it. */
enum { PNM_ME_OK = 0, PNM_ME_SET_TIME, PNM_ME_GET_X, PNM_ME_SET_X, PNM_ME_GET_DX, PNM_ME_COMPLETED,
       PNM_ME_GET_Z, PNM_ME_ENTER_EVENT, PNM_ME_NEW_DISCRETE, PNM_ME_ENTER_CONT, PNM_ME_NONFINITE,
       PNM_ME_TERMINATED, PNM_ME_ITERATIONS, PNM_ME_PAST_EVENT, PNM_ME_BAD_STEP, PNM_ME_CHATTER,
       PNM_ME_NOT_INPUT, PNM_ME_ORDER, PNM_ME_NONFINITE_DERIVATIVE, PNM_ME_SET, PNM_ME_GET };

#define PNM_ME_MAX_ITERATIONS 100
#define PNM_ME_EVENT_TOL 1e-12      /* s: how closely a state event is located */
#define PNM_ME_MAX_BISECTIONS 200   /* bisections per event (54 halve any step to the tolerance) */
#define PNM_ME_MAX_STEP_EVENTS 1000 /* state events located within one sub-step */

typedef struct {
    void *instance;
    union { pnm_set_fn v2; pnm3_set_fn v3; } set;
    union { pnm_get_fn v2; pnm3_get_fn v3; } get;
    union { pnm_get_int_fn v2; pnm3_get_int_fn v3; } get_int;
    union { pnm_get_int_fn v2; pnm3_get_bool_fn v3; } get_bool;
    pnm_me_time_fn set_time;
    pnm_me_vec_fn get_x, get_dx, get_z;
    pnm_me_set_vec_fn set_x;
    union { pnm_me_completed_fn v2; pnm3_completed_fn v3; } completed;
    pnm_me_mode_fn enter_event, enter_cont;
    union { pnm_me_discrete_fn v2; pnm3_update_fn v3; } new_discrete;
    size_t nx, nz;
    double h_int;     /* the RK4 step */
    double *work;     /* 7 nx doubles: x, k1, k2, k3, k4, xs, and x0 (the state a located step starts from) */
    double *z, *z_prev;
    double time;      /* the FMU's time (the last fmi2SetTime) */
    int time_event;   /* nextEventTimeDefined, and when */
    double next_time;
    long events;      /* events handled since initialization */
    int failed_call;  /* PNM_ME_*: what failed, at failed_time */
    double failed_time;
    int fmi3;         /* the functions above are FMI 3.0's */
    int locate;       /* locate state events within the sub-step (else: at its end) */
    /* input interpolation, as the co-simulation runtime's fmi2SetRealInputDerivatives (first
     * order): the nu Real inputs u_vr, their values as last set (u_set), their derivatives (du);
     * while interpolating, every RK4 stage sets u_set + tau du in u_stage, tau the stage's time
     * from the communication point (t_c); tau0 is the sub-step's start, (double)i * hs as the
     * runtime counts it */
    size_t nu;
    const unsigned int *u_vr;
    double *u_set, *du, *u_stage;
    int interpolating;
    double t_c, tau0;
    int extrapolated; /* the FMU's inputs are u_set + h du (set after a step, for its outputs) */
} pnm_me;

/* fmi2NewDiscreteStates, or fmi3UpdateDiscreteStates into an fmi2EventInfo */
static int me_new_discrete(pnm_me *f, pnm_event_info *info)
{
    _Bool update = 0, terminate = 0, nominals = 0, values = 0, defined = 0;
    double next = 0.0;
    int st;
    if (!f->fmi3) return f->new_discrete.v2(f->instance, info);
    st = f->new_discrete.v3(f->instance, &update, &terminate, &nominals, &values, &defined, &next);
    info->new_discrete_states_needed = update;
    info->terminate_simulation = terminate;
    info->nominals_changed = nominals;
    info->values_changed = values;
    info->next_event_time_defined = defined;
    info->next_event_time = next;
    return st;
}

/* fmi2CompletedIntegratorStep, or fmi3CompletedIntegratorStep with its one-byte Booleans */
static int me_completed(pnm_me *f, int no_set_prior, int *enter, int *terminate)
{
    _Bool e = 0, t = 0;
    int st;
    if (!f->fmi3) return f->completed.v2(f->instance, no_set_prior, enter, terminate);
    st = f->completed.v3(f->instance, no_set_prior != 0, &e, &t);
    *enter = e;
    *terminate = t;
    return st;
}

static int me_fail(pnm_me *f, int call, int st)
{
    f->failed_call = call;
    f->failed_time = f->time;
    return st > 1 ? st : 3;
}

/* fmi2SetReal / fmi3SetFloat64 and fmi2GetReal / fmi3GetFloat64 of the instance */
static int me_set(pnm_me *f, const unsigned int *vr, size_t n, const double *v)
{
    return f->fmi3 ? f->set.v3(f->instance, vr, n, v, n) : f->set.v2(f->instance, vr, n, v);
}

static int me_get(pnm_me *f, const unsigned int *vr, size_t n, double *v)
{
    return f->fmi3 ? f->get.v3(f->instance, vr, n, v, n) : f->get.v2(f->instance, vr, n, v);
}

/* The inputs tau seconds after the communication point (only while interpolating). */
static int me_inputs_at(pnm_me *f, double tau)
{
    size_t j;
    int st;
    if (!f->interpolating) return 0;
    for (j = 0; j < f->nu; j++) f->u_stage[j] = f->u_set[j] + tau * f->du[j];
    st = me_set(f, f->u_vr, f->nu, f->u_stage);
    return st > 1 ? st : 0;
}

/* After a step the FMU's inputs were left extrapolated (its outputs are those of the step's
 * end); at the next communication point they are their set values again, as in the runtime. */
static int me_restore_inputs(pnm_me *f)
{
    int st;
    if (!f->extrapolated) return 0;
    f->extrapolated = 0;
    st = me_set(f, f->u_vr, f->nu, f->u_set);
    return st > 1 ? st : 0;
}

/* Event iteration from event mode: fmi2NewDiscreteStates until settled, then continuous-time
 * mode and the event indicators afresh. */
static int me_settle(pnm_me *f)
{
    pnm_event_info info;
    int st, i;
    for (i = 0;; i++) {
        if (i == PNM_ME_MAX_ITERATIONS) return me_fail(f, PNM_ME_ITERATIONS, 3);
        memset(&info, 0, sizeof(info));
        if ((st = me_new_discrete(f, &info)) > 1) return me_fail(f, PNM_ME_NEW_DISCRETE, st);
        if (info.terminate_simulation) return me_fail(f, PNM_ME_TERMINATED, 3);
        if (!info.new_discrete_states_needed) break;
    }
    if ((st = f->enter_cont(f->instance)) > 1) return me_fail(f, PNM_ME_ENTER_CONT, st);
    f->time_event = info.next_event_time_defined != 0;
    f->next_time = info.next_event_time;
    if (f->time_event && !(f->next_time > f->time)) return me_fail(f, PNM_ME_PAST_EVENT, 3);
    if (f->nz > 0 && (st = f->get_z(f->instance, f->z_prev, f->nz)) > 1) return me_fail(f, PNM_ME_GET_Z, st);
    f->events++;
    return 0;
}

/* After fmi2ExitInitializationMode (the FMU is in event mode): settle at time t. */
PNM_EXPORT int pnm_me_initialize(void *c, double t)
{
    pnm_me *f = (pnm_me *)c;
    f->time = t;
    f->events = -1; /* the initial event iteration is not an event of the run */
    f->failed_call = PNM_ME_OK;
    f->interpolating = 0; /* a new run: no input derivatives (as fmi2Reset clears them) */
    f->extrapolated = 0;
    if (f->nu > 0) {
        int st;
        memset(f->du, 0, f->nu * sizeof(double));
        /* the inputs' values as initialized: what interpolation starts from until they are set */
        if ((st = me_get(f, f->u_vr, f->nu, f->u_set)) > 1) return me_fail(f, PNM_ME_GET, st);
    }
    return me_settle(f);
}

/* One RK4 step of size hs from f->time, ending at t1 (pnm_solver.c's rk4, the same
 * operations: hs is the sub-step itself, not t1 - t0, which rounds); tau: f->time from the
 * communication point, for interpolated inputs. */
static int me_rk4(pnm_me *f, double t1, double hs, double *x0, double tau)
{
    const size_t nx = f->nx;
    double *x = f->work, *k1 = x + nx, *k2 = k1 + nx, *k3 = k2 + nx, *k4 = k3 + nx, *xs = k4 + nx;
    double t0 = f->time;
    size_t i;
    int st;
    if ((st = f->get_x(f->instance, x, nx)) > 1) return me_fail(f, PNM_ME_GET_X, st);
    if (x0) memcpy(x0, x, nx * sizeof(double)); /* the start, should the step have to be located */
    if ((st = f->set_time(f->instance, t0)) > 1) return me_fail(f, PNM_ME_SET_TIME, st);
    if ((st = me_inputs_at(f, tau)) != 0) return me_fail(f, PNM_ME_SET, st);
    if ((st = f->get_dx(f->instance, k1, nx)) > 1) return me_fail(f, PNM_ME_GET_DX, st);
    for (i = 0; i < nx; i++) xs[i] = x[i] + 0.5 * hs * k1[i];
    f->time = t0 + 0.5 * hs;
    if ((st = f->set_time(f->instance, f->time)) > 1) return me_fail(f, PNM_ME_SET_TIME, st);
    if ((st = me_inputs_at(f, tau + 0.5 * hs)) != 0) return me_fail(f, PNM_ME_SET, st);
    if ((st = f->set_x(f->instance, xs, nx)) > 1) return me_fail(f, PNM_ME_SET_X, st);
    if ((st = f->get_dx(f->instance, k2, nx)) > 1) return me_fail(f, PNM_ME_GET_DX, st);
    for (i = 0; i < nx; i++) xs[i] = x[i] + 0.5 * hs * k2[i];
    if ((st = f->set_x(f->instance, xs, nx)) > 1) return me_fail(f, PNM_ME_SET_X, st);
    if ((st = f->get_dx(f->instance, k3, nx)) > 1) return me_fail(f, PNM_ME_GET_DX, st);
    for (i = 0; i < nx; i++) xs[i] = x[i] + hs * k3[i];
    f->time = t1;
    if ((st = f->set_time(f->instance, t1)) > 1) return me_fail(f, PNM_ME_SET_TIME, st);
    if ((st = me_inputs_at(f, tau + hs)) != 0) return me_fail(f, PNM_ME_SET, st);
    if ((st = f->set_x(f->instance, xs, nx)) > 1) return me_fail(f, PNM_ME_SET_X, st);
    if ((st = f->get_dx(f->instance, k4, nx)) > 1) return me_fail(f, PNM_ME_GET_DX, st);
    for (i = 0; i < nx; i++) {
        x[i] += hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!isfinite(x[i])) return me_fail(f, PNM_ME_NONFINITE, 3);
    }
    if ((st = f->set_x(f->instance, x, nx)) > 1) return me_fail(f, PNM_ME_SET_X, st);
    return 0;
}

/* Has an event indicator changed sign since the last accepted step (z against z_prev)? */
static int me_crossed(const pnm_me *f)
{
    size_t i;
    for (i = 0; i < f->nz; i++)
        if ((f->z[i] > 0.0) != (f->z_prev[i] > 0.0)) return 1;
    return 0;
}

/* The FMU back at time t0 with the states x0 (the start of a step being located). */
static int me_restart(pnm_me *f, double t0, const double *x0)
{
    int st;
    f->time = t0;
    if ((st = f->set_time(f->instance, t0)) > 1) return me_fail(f, PNM_ME_SET_TIME, st);
    if ((st = f->set_x(f->instance, x0, f->nx)) > 1) return me_fail(f, PNM_ME_SET_X, st);
    return 0;
}

/* One RK4 step from f->time to t1 (of size hs), its event indicators in z. If one of them
 * changed sign and events are located, the step is shortened to the first time at which one
 * has: bisection of [t0, t1], each trial one RK4 step from t0. The FMU is left at the accepted
 * time (f->time), z holding its indicators there. */
static int me_step_located(pnm_me *f, double t1, double hs, double tau)
{
    const double t0 = f->time;
    double *x0 = f->work + 6 * f->nx, left = t0, right = t1, tm;
    int st, k;
    const int locate = f->locate && f->nz > 0;
    if ((st = me_rk4(f, t1, hs, locate ? x0 : NULL, tau)) != 0) return st;
    if (f->nz == 0) return 0;
    if ((st = f->get_z(f->instance, f->z, f->nz)) > 1) return me_fail(f, PNM_ME_GET_Z, st);
    if (!locate || !me_crossed(f)) return 0;
    for (k = 0; k < PNM_ME_MAX_BISECTIONS && right - left > PNM_ME_EVENT_TOL; k++) {
        tm = left + 0.5 * (right - left);
        if (!(tm > left && tm < right)) break; /* no double between them */
        if ((st = me_restart(f, t0, x0)) != 0) return st;
        if ((st = me_rk4(f, tm, tm - t0, NULL, tau)) != 0) return st;
        if ((st = f->get_z(f->instance, f->z, f->nz)) > 1) return me_fail(f, PNM_ME_GET_Z, st);
        if (me_crossed(f)) right = tm;
        else left = tm;
    }
    if (right == t1 && f->time == t1) return 0; /* never shortened: the FMU holds the full step's z */
    if ((st = me_restart(f, t0, x0)) != 0) return st;
    if ((st = me_rk4(f, right, right == t1 ? hs : right - t0, NULL, tau)) != 0) return st;
    if ((st = f->get_z(f->instance, f->z, f->nz)) > 1) return me_fail(f, PNM_ME_GET_Z, st);
    return 0;
}

/* From f->time to t_end (a sub-step of hs): RK4, fmi2CompletedIntegratorStep, then any event;
 * a time event inside the sub-step cuts it there, a located state event ends the accepted step
 * where it falls, and the rest is integrated after each (the next piece ends at the next time
 * event, as the last event announced it, or at t_end). */
static int me_advance(pnm_me *f, double t_end, double hs, int no_set_prior)
{
    int st, enter, terminate, event, n;
    double t_to = t_end, tau = f->tau0; /* the first piece starts where the sub-step does */
    size_t i;
    if (f->time_event && f->next_time < t_end) { /* a time event inside the sub-step */
        t_to = f->next_time;
        hs = t_to - f->time;
    }
    for (n = 0;; n++) {
        if (n == PNM_ME_MAX_STEP_EVENTS) return me_fail(f, PNM_ME_CHATTER, 3);
        enter = 0;
        terminate = 0;
        if (f->nx > 0 && hs > 0.0) {
            if ((st = me_step_located(f, t_to, hs, tau)) != 0) return st;
        } else {
            if ((st = f->set_time(f->instance, t_to)) > 1) return me_fail(f, PNM_ME_SET_TIME, st);
            f->time = t_to;
            if (f->nz > 0 && (st = f->get_z(f->instance, f->z, f->nz)) > 1) return me_fail(f, PNM_ME_GET_Z, st);
        }
        if ((st = me_completed(f, no_set_prior, &enter, &terminate)) > 1) return me_fail(f, PNM_ME_COMPLETED, st);
        if (terminate) return me_fail(f, PNM_ME_TERMINATED, 3);
        event = enter || (f->time_event && f->next_time <= f->time) || me_crossed(f);
        if (!event) {
            for (i = 0; i < f->nz; i++) f->z_prev[i] = f->z[i];
        } else {
            if ((st = f->enter_event(f->instance)) > 1) return me_fail(f, PNM_ME_ENTER_EVENT, st);
            if ((st = me_settle(f)) != 0) return st;
        }
        if (!(f->time < t_end)) return 0;
        /* the rest of the sub-step, after a located event, up to a time event announced in it */
        t_to = f->time_event && f->next_time < t_end ? f->next_time : t_end;
        hs = t_to - f->time;
        tau = f->time - f->t_c;
    }
}

PNM_EXPORT int pnm_me_do_step(void *c, double t, double h, int no_set_prior)
{
    pnm_me *f = (pnm_me *)c;
    double ratio = h / f->h_int, nd = ceil(ratio - 1e-9 * ratio), hs, t_end;
    unsigned long long n, i;
    int st;
    if (!(h > 0.0) || !(nd < 1e15)) { f->time = t; return me_fail(f, PNM_ME_BAD_STEP, 3); }
    if ((st = me_restore_inputs(f)) != 0) { f->time = t; return me_fail(f, PNM_ME_SET, st); }
    n = nd < 1.0 ? 1u : (unsigned long long)nd;
    hs = fabs((double)n * f->h_int - h) <= 1e-9 * h ? f->h_int : h / (double)n;
    f->time = t;
    f->t_c = t;
    for (i = 0; i < n; i++) {
        t_end = i + 1 == n ? t + h : t + (double)(i + 1) * hs;
        f->tau0 = (double)i * hs;
        if ((st = me_advance(f, t_end, hs, no_set_prior)) != 0) return st;
    }
    /* the outputs at the step's end, of the inputs as interpolated there (the runtime's) */
    if ((st = me_inputs_at(f, h)) != 0) return me_fail(f, PNM_ME_SET, st);
    f->extrapolated = f->interpolating;
    return 0;
}

PNM_EXPORT int pnm_me_set_real(void *c, const unsigned int *vr, size_t n, const double *v)
{
    pnm_me *f = (pnm_me *)c;
    size_t i, j;
    int st = me_restore_inputs(f); /* the others back at their set values, as the runtime's */
    if (st != 0) return st;
    st = me_set(f, vr, n, v);
    if (st <= 1) { /* an input's value: what interpolation starts from */
        for (i = 0; i < n; i++)
            for (j = 0; j < f->nu; j++)
                if (vr[i] == f->u_vr[j]) f->u_set[j] = v[i];
    }
    return st;
}

/* fmi2SetRealInputDerivatives for a Model Exchange instance, whose RK4 the adapters run: first
 * derivatives of inputs, kept until set again (0 ends one), cleared by pnm_me_initialize. The
 * interpolation starts from the inputs' values as set with pnm_me_set_real (fmi.SlaveME sets
 * them only so) or as initialized. A refused call (not an input, another order, a non-finite
 * value) changes nothing. */
PNM_EXPORT int pnm_me_set_input_derivatives(void *c, const unsigned int *vr, size_t n, const int *order,
                                            const double *v)
{
    pnm_me *f = (pnm_me *)c;
    size_t i, j;
    int st;
    f->failed_call = PNM_ME_OK;
    for (i = 0; i < n; i++) {
        for (j = 0; j < f->nu && f->u_vr[j] != vr[i]; j++) {}
        if (j == f->nu) return me_fail(f, PNM_ME_NOT_INPUT, 3);
        if (order[i] != 1) return me_fail(f, PNM_ME_ORDER, 3);
        if (!isfinite(v[i])) return me_fail(f, PNM_ME_NONFINITE_DERIVATIVE, 3);
    }
    if ((st = me_restore_inputs(f)) != 0) return me_fail(f, PNM_ME_SET, st);
    for (i = 0; i < n; i++)
        for (j = 0; j < f->nu; j++)
            if (f->u_vr[j] == vr[i]) f->du[j] = v[i];
    f->interpolating = 0;
    for (j = 0; j < f->nu; j++)
        if (f->du[j] != 0.0) f->interpolating = 1;
    return 0;
}

PNM_EXPORT int pnm_me_get_real(void *c, const unsigned int *vr, size_t n, double *v)
{
    return me_get((pnm_me *)c, vr, n, v);
}

PNM_EXPORT int pnm_me_get_integer(void *c, const unsigned int *vr, size_t n, int *v)
{
    pnm_me *f = (pnm_me *)c;
    return f->fmi3 ? f->get_int.v3(f->instance, vr, n, v, n) : f->get_int.v2(f->instance, vr, n, v);
}

PNM_EXPORT int pnm_me_get_boolean(void *c, const unsigned int *vr, size_t n, int *v)
{
    pnm_me *f = (pnm_me *)c;
    return f->fmi3 ? widened_booleans(f->get_bool.v3, f->instance, vr, n, v) : f->get_bool.v2(f->instance, vr, n, v);
}

/* Present from the build whose pnm_coupled_loop takes muscle_every: the caller uses no older one. */
PNM_EXPORT int pnm_multirate(void) { return 1; }
/* Present from the build whose pnm_fmu has set_der (the finger's interpolated inputs). */
PNM_EXPORT int pnm_interpolating(void) { return 1; }

/* Which FMU and which call failed (fail[1], fail[2]). */
enum { PNM_AGONIST = 0, PNM_ANTAGONIST = 1, PNM_FINGER = 2, PNM_BUTTON = 3 };
enum { PNM_SET = 0, PNM_STEP = 1, PNM_GET = 2, PNM_GET_TYPED = 3, PNM_SET_DER = 4 };

/* The loop's state between steps, as the Python loop names it. */
enum { S_S, S_V, S_V_LAST, S_F_DRIVE, S_FC, S_B0, S_B1, S_B1_PREV, S_N };

static int pnm_call(pnm_fmu *f, double t, double h, int *call)
{
    int st;
    size_t j;
    if (f->in_a != NULL) {
        for (j = 0; j < f->n_in; j++) f->in_val[j] = f->in_val[j] * f->in_a[j] + f->in_b[j];
    }
    st = f->set(f->component, f->in_vr, f->n_in, f->in_val);
    if (st > 1) { *call = PNM_SET; return st; }
    if (f->set_der != NULL) {
        st = f->set_der(f->component, f->der_vr, f->n_der, f->der_order, f->der_val);
        if (st > 1) { *call = PNM_SET_DER; return st; }
    }
    st = f->step(f->component, t, h, 1);
    if (st > 1) { *call = PNM_STEP; return st; }
    st = f->get(f->component, f->out_vr, f->n_out, f->out_val);
    if (st > 1) { *call = PNM_GET; return st; }
    if (f->out_a != NULL) {
        for (j = 0; j < f->n_out; j++) f->out_val[j] = f->out_val[j] * f->out_a[j] + f->out_b[j];
    }
    if (f->n_typed > 0) {
        size_t i;
        st = f->get_typed(f->component, f->typed_vr, f->n_typed, f->typed_val);
        if (st > 1) { *call = PNM_GET_TYPED; return st; }
        for (i = 0; i < f->n_typed; i++) {
            f->out_val[f->n_out + i] = f->typed_boolean ? (f->typed_val[i] ? 1.0 : 0.0) : (double)f->typed_val[i];
        }
    }
    return 0;
}

/* Steps k = 0 .. n-1 at t = times[k]; a row of 13 signals into rec after every
 * record_every-th step (the order of cosim.SIGNALS). The muscles step every muscle_every-th
 * step over muscle_every steps (a multirate master), the finger and the button every step,
 * given the muscles' force interpolated linearly over the muscles' step. Returns 0, or the
 * failing fmi2Status with fail = {k, fmu, call}; state holds the loop's state at that moment. */
PNM_EXPORT int pnm_coupled_loop(pnm_fmu *ag, pnm_fmu *an, pnm_fmu *fi, pnm_fmu *bu,
                                const double *ua, const double *un, const double *times, long n,
                                double h, double L0, double s_rest, long record_every,
                                double *state, double *rec, long *fail, long muscle_every)
{
    double s = state[S_S], v = state[S_V], v_last = state[S_V_LAST];
    double f_drive = state[S_F_DRIVE], fc = state[S_FC], b0 = state[S_B0], b1 = state[S_B1];
    double b1_prev = state[S_B1_PREV];
    double *fdv = fi->der_val;
    double *aiv = ag->in_val, *aov = ag->out_val, *niv = an->in_val, *nov = an->out_val;
    double *fiv = fi->in_val, *fov = fi->out_val, *biv = bu->in_val, *bov = bu->out_val;
    const long m = muscle_every;
    const double hm = h * (double)m;
    double f_start = f_drive, f_end = f_drive;
    long k, row = 0;
    int st = 0, call = 0, who = 0;

    for (k = 0; k < n; k++) {
        double t = times[k];
        long j = k % m;
        double fa, fb;

        if (j == 0) { /* the muscles' step from t to t + hm */
            double dv = v - v_last;
            double v_end, disp;
            v_last = v;
            v_end = v + dv;
            disp = s + (v + 0.5 * dv) * hm - s_rest;
            aiv[0] = ua[k];
            aiv[1] = L0 + disp;
            aiv[2] = v_end;
            if ((st = pnm_call(ag, t, hm, &call)) != 0) { who = PNM_AGONIST; break; }
            niv[0] = un[k];
            niv[1] = L0 - disp;
            niv[2] = -v_end;
            if ((st = pnm_call(an, t, hm, &call)) != 0) { who = PNM_ANTAGONIST; break; }
            f_start = f_drive;
            f_end = -aov[0] + nov[0];
            f_drive = f_end;
        }
        /* the finger's step: the trapezoid of the muscles' force interpolated over their step */
        fa = f_start + (f_end - f_start) * ((double)j / (double)m);
        fb = j + 1 == m ? f_end : f_start + (f_end - f_start) * ((double)(j + 1) / (double)m);
        fiv[1] = b0;
        fiv[2] = b1;
        if (fi->set_der == NULL) { /* held over the step: the mean force */
            fiv[0] = 0.5 * (fa + fb);
        } else { /* interpolated: the force from fa to fb, the cap on from its last acceleration */
            fiv[0] = fa;
            fdv[0] = (fb - fa) / h;
            fdv[1] = b1;
            fdv[2] = (b1 - b1_prev) / h;
        }
        if ((st = pnm_call(fi, t, h, &call)) != 0) { who = PNM_FINGER; break; }
        s = fov[0];
        v = fov[1];
        biv[0] = 0.5 * (fc + fov[2]);
        fc = fov[2];
        biv[1] = s;
        if ((st = pnm_call(bu, t, h, &call)) != 0) { who = PNM_BUTTON; break; }
        b0 = bov[0];
        b1_prev = b1;
        b1 = bov[1];
        if ((k + 1) % record_every == 0) {
            double *r = rec + 13 * row++;
            r[0] = fov[0]; r[1] = fov[1]; r[2] = fov[2]; r[3] = fov[3];
            r[4] = bov[0]; r[5] = bov[1]; r[6] = bov[2];
            r[7] = aov[0]; r[8] = nov[0]; r[9] = aov[1]; r[10] = nov[1]; r[11] = aov[2]; r[12] = nov[2];
        }
    }
    state[S_S] = s; state[S_V] = v; state[S_V_LAST] = v_last;
    state[S_F_DRIVE] = f_drive; state[S_FC] = fc; state[S_B0] = b0; state[S_B1] = b1;
    state[S_B1_PREV] = b1_prev;
    if (st != 0) {
        fail[0] = k;
        fail[1] = who;
        fail[2] = call;
        return st;
    }
    return 0;
}
