/*
 * pyneuromech FMI 2.0 runtime: the FMI 2.0 co-simulation entry points, and the model
 * exchange ones when the model header asks for them (PNM_MODEL_EXCHANGE).
 *
 * Every entry point checks the instance pointer, the calling sequence (the phase of
 * the instance) and its arguments, and reports problems through the fmi2CallbackLogger.
 * Rejected calls return fmi2Error and leave the instance unchanged; a failed
 * computation (NaN/Inf, model evaluation error) puts the instance into the error
 * phase, from which fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance recover.
 *
 * Log categories: logEvents, logStatusError, logStatusWarning, logAll.  Error and
 * warning messages are enabled by default; logEvents and logAll follow the loggingOn
 * argument of fmi2Instantiate.  fmi2SetDebugLogging(on, 0, NULL) switches logEvents and
 * logAll; naming categories explicitly switches exactly those (including the status
 * categories).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "pnm_runtime.h"

#define ME_PHASES (PNM_EVENT_MODE | PNM_CONT_MODE)
#define ALL_PHASES (PNM_INSTANTIATED | PNM_INIT_MODE | PNM_STEP_COMPLETE | PNM_STEP_FAILED | PNM_TERMINATED | PNM_ERROR \
                    | ME_PHASES)
#define GET_PHASES (PNM_INIT_MODE | PNM_STEP_COMPLETE | PNM_STEP_FAILED | PNM_TERMINATED | PNM_ERROR | ME_PHASES)
#define SET_PHASES (PNM_INSTANTIATED | PNM_INIT_MODE | PNM_STEP_COMPLETE | ME_PHASES)
#define STATE_PHASES ALL_PHASES

#define SERIAL_MAGIC "PNMFMUS1"
#define SERIAL_MAGIC_LEN 8
#define SERIAL_SIZE (SERIAL_MAGIC_LEN + sizeof(unsigned long long) + sizeof(PnmState))

/* ------------------------------------------------------------------------ logging */

void pnm_log(PnmInstance *inst, fmi2Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    char escaped[2048];
    size_t i, j;
    va_list args;
    int enabled;

    if (!inst || !inst->logger) {
        return;
    }
    if (strcmp(category, "logStatusError") == 0) {
        enabled = inst->log_status_error || inst->log_all;
    } else if (strcmp(category, "logStatusWarning") == 0) {
        enabled = inst->log_status_warning || inst->log_all;
    } else if (strcmp(category, "logEvents") == 0) {
        enabled = inst->log_events || inst->log_all;
    } else {
        enabled = inst->log_all;
    }
    if (!enabled) {
        return;
    }
    va_start(args, fmt);
    vsnprintf(buf, sizeof(buf), fmt, args);
    va_end(args);
    /* the logger interprets the message as a format string: escape '%' */
    for (i = 0, j = 0; buf[i] != '\0' && j + 2 < sizeof(escaped); i++) {
        if (buf[i] == '%') {
            escaped[j++] = '%';
        }
        escaped[j++] = buf[i];
    }
    escaped[j] = '\0';
    inst->logger(inst->environment, inst->instance_name ? inst->instance_name : "?", status, category, escaped);
}

static const char *phase_name(int phase)
{
    switch (phase) {
    case PNM_INSTANTIATED: return "instantiated";
    case PNM_INIT_MODE: return "initialization mode";
    case PNM_STEP_COMPLETE: return "step complete";
    case PNM_STEP_FAILED: return "step failed";
    case PNM_TERMINATED: return "terminated";
    case PNM_ERROR: return "error";
    case PNM_EVENT_MODE: return "event mode";
    case PNM_CONT_MODE: return "continuous-time mode";
    default: return "unknown";
    }
}

/* Check the instance pointer and the calling sequence. */
static int invalid_call(PnmInstance *inst, const char *function, int allowed)
{
    if (!inst) {
        return 1; /* nothing to log to */
    }
    if (inst->log_all) {
        pnm_log(inst, fmi2OK, "logAll", "%s called in phase \"%s\".", function, phase_name(inst->s.phase));
    }
    if (!(inst->s.phase & allowed)) {
        pnm_log_error(inst, "%s must not be called in phase \"%s\".", function, phase_name(inst->s.phase));
        return 1;
    }
    return 0;
}

static int null_argument(PnmInstance *inst, const char *function, const char *name, const void *pointer)
{
    if (pointer == NULL) {
        pnm_log_error(inst, "%s: argument %s must not be NULL.", function, name);
        return 1;
    }
    return 0;
}

#define CHECK_CALL(function, allowed) \
    PnmInstance *inst = (PnmInstance *)c; \
    if (invalid_call(inst, function, allowed)) return fmi2Error

#define CHECK_NOT_NULL(function, arg) \
    if (null_argument(inst, function, #arg, (const void *)(arg))) return fmi2Error

/* ------------------------------------------------------------------ defaults */

static void set_defaults(PnmInstance *inst)
{
    PnmState *s = &inst->s;
    memset(s, 0, sizeof(*s));
    strncpy(s->guid, PNM_GUID, PNM_GUID_CAPACITY - 1);
    s->phase = PNM_INSTANTIATED;
    s->h_int = PNM_INTERNAL_STEP;
    memcpy(s->x, pnm_x_start, sizeof(s->x));
    memcpy(s->u, pnm_u_start, sizeof(s->u));
    memcpy(s->p, pnm_p_start, sizeof(s->p));
    s->initial_valid = 0;
}

/* ---------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

static int set_category(PnmInstance *inst, const char *name, int on)
{
    if (strcmp(name, "logEvents") == 0) inst->log_events = on;
    else if (strcmp(name, "logStatusError") == 0) inst->log_status_error = on;
    else if (strcmp(name, "logStatusWarning") == 0) inst->log_status_warning = on;
    else if (strcmp(name, "logAll") == 0) inst->log_all = on;
    else return 1;
    return 0;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    size_t i;
    CHECK_CALL("fmi2SetDebugLogging", ALL_PHASES);
    if (nCategories == 0) {
        inst->log_events = loggingOn ? 1 : 0;
        inst->log_all = loggingOn ? 1 : 0;
        return fmi2OK;
    }
    CHECK_NOT_NULL("fmi2SetDebugLogging", categories);
    for (i = 0; i < nCategories; i++) {
        if (categories[i] == NULL || set_category(inst, categories[i], loggingOn ? 1 : 0) != 0) {
            pnm_log_error(inst, "fmi2SetDebugLogging: unknown log category \"%s\" (known: logEvents, "
                          "logStatusError, logStatusWarning, logAll).", categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    PnmInstance *inst;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;

    if (!functions || !functions->allocateMemory || !functions->freeMemory) {
        if (functions && functions->logger) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: allocateMemory and freeMemory callbacks are required.");
        }
        return NULL;
    }
    if (!functions->logger) {
        return NULL; /* the logger is required by FMI 2.0 */
    }
    if (!instanceName || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "?", fmi2Error, "logStatusError",
                          "fmi2Instantiate: instanceName must be a non-empty string.");
        return NULL;
    }
    if (!((fmuType == fmi2CoSimulation && PNM_CO_SIMULATION) || (fmuType == fmi2ModelExchange && PNM_MODEL_EXCHANGE))) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                          PNM_MODEL_EXCHANGE && PNM_CO_SIMULATION ? "fmi2Instantiate: unknown fmuType."
                          : PNM_MODEL_EXCHANGE ? "fmi2Instantiate: this FMU supports model exchange only."
                          : "fmi2Instantiate: this FMU supports co-simulation only.");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, PNM_GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                          "fmi2Instantiate: the GUID does not match the GUID of this binary.");
        return NULL;
    }

    inst = (PnmInstance *)functions->allocateMemory(1, sizeof(PnmInstance));
    if (!inst) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                          "fmi2Instantiate: out of memory.");
        return NULL;
    }
    memset(inst, 0, sizeof(*inst));
    len = strlen(instanceName);
    inst->instance_name = (char *)functions->allocateMemory(len + 1, 1);
    if (!inst->instance_name) {
        functions->freeMemory(inst);
        return NULL;
    }
    memcpy(inst->instance_name, instanceName, len + 1);
    inst->model_exchange = fmuType == fmi2ModelExchange;
    inst->logger = functions->logger;
    inst->allocate_memory = functions->allocateMemory;
    inst->free_memory = functions->freeMemory;
    inst->environment = functions->componentEnvironment;
    inst->log_status_error = 1;
    inst->log_status_warning = 1;
    inst->log_events = loggingOn ? 1 : 0;
    inst->log_all = 0;
    set_defaults(inst);
    pnm_log(inst, fmi2OK, "logEvents", "Instantiated %s (%s).", PNM_MODEL_IDENTIFIER, PNM_GUID);
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    PnmInstance *inst = (PnmInstance *)c;
    fmi2CallbackFreeMemory free_memory;
    if (!inst) {
        return;
    }
    if (inst->log_all) {
        pnm_log(inst, fmi2OK, "logAll", "fmi2FreeInstance called in phase \"%s\".", phase_name(inst->s.phase));
    }
    free_memory = inst->free_memory;
    free_memory(inst->instance_name);
    free_memory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    CHECK_CALL("fmi2SetupExperiment", PNM_INSTANTIATED);
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime)) {
        pnm_log_error(inst, "fmi2SetupExperiment: startTime must be finite.");
        return fmi2Error;
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        pnm_log_error(inst, "fmi2SetupExperiment: stopTime = %g is before startTime = %g.", stopTime, startTime);
        return fmi2Error;
    }
    inst->s.start_time = startTime;
    inst->s.time = startTime;
    inst->s.grid_origin = startTime;
    inst->s.steps = 0;
    inst->s.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->s.stop_time = stopTimeDefined ? stopTime : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK_CALL("fmi2EnterInitializationMode", PNM_INSTANTIATED);
    inst->s.phase = PNM_INIT_MODE;
    inst->s.initial_valid = 0;
    inst->s.outputs_valid = 0;
    inst->s.derivatives_valid = 0;
    pnm_log(inst, fmi2OK, "logEvents", "Entered initialization mode at t = %.17g.", inst->s.time);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    int i;
    CHECK_CALL("fmi2ExitInitializationMode", PNM_INIT_MODE);
    if (pnm_update_initial(inst) != fmi2OK) {
        inst->s.phase = PNM_ERROR;
        return fmi2Error;
    }
    for (i = 0; i < PNM_NX; i++) {
        if (!isfinite(inst->s.x[i])) {
            pnm_log_error(inst, "The start value of the state \"%s\" is %g.",
                          pnm_variable_names[PNM_VR_X + (unsigned)i], inst->s.x[i]);
            inst->s.phase = PNM_ERROR;
            return fmi2Error;
        }
    }
    if (pnm_update_outputs(inst) != fmi2OK) {
        inst->s.phase = PNM_ERROR;
        return fmi2Error;
    }
    inst->s.grid_origin = inst->s.time;
    inst->s.steps = 0;
    inst->s.last_successful_time = inst->s.time;
    inst->s.phase = inst->model_exchange ? PNM_EVENT_MODE : PNM_STEP_COMPLETE;
    pnm_log(inst, fmi2OK, "logEvents", "Initialized at t = %.17g (internal step %g s).", inst->s.time, inst->s.h_int);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK_CALL("fmi2Terminate", PNM_STEP_COMPLETE | PNM_STEP_FAILED | ME_PHASES);
    inst->s.phase = PNM_TERMINATED;
    pnm_log(inst, fmi2OK, "logEvents", "Terminated at t = %.17g.", inst->s.time);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK_CALL("fmi2Reset", ALL_PHASES);
    set_defaults(inst);
    pnm_log(inst, fmi2OK, "logEvents", "Reset.");
    return fmi2OK;
}

/* ------------------------------------------------------------ get / set values */

/* The storage of a (valid) value reference. */
static double *real_slot(PnmState *s, fmi2ValueReference r)
{
    if (r == PNM_VR_TIME) return &s->time;
#if PNM_NX > 0
    if (r < PNM_VR_DX) return &s->x[r - PNM_VR_X];
    if (r < PNM_VR_U) return &s->dx[r - PNM_VR_DX];
#endif
#if PNM_NU > 0
    if (r < PNM_VR_Y) return &s->u[r - PNM_VR_U];
#endif
#if PNM_NY + PNM_NL > 0
    if (r < PNM_VR_P) return &s->y[r - PNM_VR_Y];
#endif
#if PNM_NP > 0
    if (r < PNM_VR_HINT) return &s->p[r - PNM_VR_P];
#endif
    return &s->h_int;
}

static fmi2Status check_vrs(PnmInstance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                            const void *values)
{
    size_t i;
    if (nvr == 0) {
        return fmi2OK;
    }
    CHECK_NOT_NULL(function, vr);
    CHECK_NOT_NULL(function, values);
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= PNM_NVR) {
            pnm_log_error(inst, "%s: unknown value reference %u.", function, (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* The FMI type of a valid value reference: an Integer or Boolean parameter or output, else Real. */
static int vr_type(fmi2ValueReference r)
{
#if PNM_NP > 0
    if (r >= PNM_VR_P && r < PNM_VR_HINT) return pnm_p_type[r - PNM_VR_P];
#endif
#if PNM_NY > 0
    if (r >= PNM_VR_Y && r < PNM_VR_L) return pnm_y_type[r - PNM_VR_Y];
#endif
    (void)r;
    return PNM_REAL;
}

static const char *type_name(int type)
{
    return type == PNM_INTEGER ? "Integer" : type == PNM_BOOLEAN ? "Boolean" : "Real";
}

/* check_vrs, and every reference of FMI type `type`: a get/set of the wrong type names it. */
static fmi2Status check_typed_vrs(PnmInstance *inst, const char *function, const fmi2ValueReference vr[],
                                  size_t nvr, const void *values, int type)
{
    size_t i;
    if (check_vrs(inst, function, vr, nvr, values) != fmi2OK) return fmi2Error;
    if (PNM_N_TYPED == 0 && type == PNM_REAL) return fmi2OK; /* every variable is a Real */
    for (i = 0; i < nvr; i++) {
        int t = vr_type(vr[i]);
        if (t != type) { /* "fmi2SetReal: "n" is an Integer variable; use fmi2SetInteger." */
            pnm_log_error(inst, "%s: \"%s\" is a%s %s variable; use %.7s%s.", function, pnm_variable_names[vr[i]],
                          t == PNM_INTEGER ? "n" : "", type_name(t), function, type_name(t));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    int need_out = 0, need_der = 0;
    CHECK_CALL("fmi2GetReal", GET_PHASES);
    if (check_typed_vrs(inst, "fmi2GetReal", vr, nvr, value, PNM_REAL) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= PNM_VR_Y && vr[i] < PNM_VR_P) need_out = 1;
        if (vr[i] >= PNM_VR_DX && vr[i] < PNM_VR_U) need_der = 1;
    }
    if (inst->s.phase == PNM_INIT_MODE || need_out || need_der) {
        if (inst->s.phase == PNM_INIT_MODE && pnm_update_initial(inst) != fmi2OK) return fmi2Error;
        if (need_out && pnm_update_outputs(inst) != fmi2OK) return fmi2Error;
        if (need_der && pnm_update_derivatives(inst) != fmi2OK) return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        value[i] = *real_slot(&inst->s, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    int phase;
    CHECK_CALL("fmi2SetReal", SET_PHASES);
    if (check_typed_vrs(inst, "fmi2SetReal", vr, nvr, value, PNM_REAL) != fmi2OK) return fmi2Error;
    phase = inst->s.phase;
    /* check everything first so that a rejected call changes nothing */
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        const char *name = pnm_variable_names[r];
        int before_init = (phase == PNM_INSTANTIATED || phase == PNM_INIT_MODE);
        if (r >= PNM_VR_U && r < PNM_VR_Y) {
            continue; /* inputs: always settable */
        }
        if (r >= PNM_VR_P) {
            if (!before_init) {
                pnm_log_error(inst, "fmi2SetReal: the fixed parameter \"%s\" cannot be set after initialization.", name);
                return fmi2Error;
            }
            if (r == PNM_VR_HINT && !(value[i] > 0.0 && isfinite(value[i]))) {
                pnm_log_error(inst, "fmi2SetReal: \"%s\" must be positive and finite, not %g.", name, value[i]);
                return fmi2Error;
            }
            continue;
        }
#if PNM_NX > 0
        if (r >= PNM_VR_X && r < PNM_VR_DX && pnm_x_exact[r - PNM_VR_X]) {
            if (!before_init) {
                pnm_log_error(inst, "fmi2SetReal: the start value of the state \"%s\" cannot be set after initialization.", name);
                return fmi2Error;
            }
            continue;
        }
#endif
        if (r == PNM_VR_TIME) {
            pnm_log_error(inst, "fmi2SetReal: the independent variable \"%s\" cannot be set.", name);
        } else if (r >= PNM_VR_Y && r < PNM_VR_L) {
            pnm_log_error(inst, "fmi2SetReal: \"%s\" is an output and cannot be set.", name);
        } else {
            pnm_log_error(inst, "fmi2SetReal: \"%s\" is calculated by the model and cannot be set.", name);
        }
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        *real_slot(&inst->s, vr[i]) = value[i];
        if (vr[i] >= PNM_VR_P && vr[i] < PNM_VR_HINT) {
            inst->s.initial_valid = 0;
        }
    }
    if (nvr > 0) {
        inst->s.outputs_valid = 0;
        inst->s.derivatives_valid = 0;
        inst->s.out_tau = 0.0; /* an input set now holds at the communication point */
    }
    return fmi2OK;
}

static fmi2Status no_such_variables(PnmInstance *inst, const char *function, const fmi2ValueReference vr[],
                                    size_t nvr, const void *values)
{
    if (nvr == 0) {
        return fmi2OK;
    }
    CHECK_NOT_NULL(function, vr);
    CHECK_NOT_NULL(function, values);
    pnm_log_error(inst, "%s: unknown value reference %u (this FMU has no variables of this type).", function,
                  (unsigned)vr[0]);
    return fmi2Error;
}

/* Integer and Boolean variables are parameters (held as doubles in PnmState.p) and outputs
 * (computed as doubles in PnmState.y: an Integer output is rounded, a Boolean one is true
 * when not 0). Outputs are brought up to date first, as fmi2GetReal does. */
static fmi2Status typed_values(PnmInstance *inst, const fmi2ValueReference vr[], size_t nvr, double *out)
{
    size_t i;
    int need_out = 0;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= PNM_VR_Y && vr[i] < PNM_VR_P) need_out = 1;
    }
    if (need_out) {
        if (inst->s.phase == PNM_INIT_MODE && pnm_update_initial(inst) != fmi2OK) return fmi2Error;
        if (pnm_update_outputs(inst) != fmi2OK) return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        out[i] = *real_slot(&inst->s, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    double v[PNM_NVR];
    CHECK_CALL("fmi2GetInteger", GET_PHASES);
    if (check_typed_vrs(inst, "fmi2GetInteger", vr, nvr, value, PNM_INTEGER) != fmi2OK) return fmi2Error;
    if (nvr > PNM_NVR) {
        pnm_log_error(inst, "fmi2GetInteger: %u values for at most %u variables.", (unsigned)nvr, (unsigned)PNM_NVR);
        return fmi2Error;
    }
    if (typed_values(inst, vr, nvr, v) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        double r = floor(v[i] + 0.5);
        if (!(r >= -2147483648.0 && r <= 2147483647.0)) { /* also NaN */
            pnm_log_error(inst, "fmi2GetInteger: \"%s\" = %g lies outside the range of an Integer.",
                          pnm_variable_names[vr[i]], v[i]);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) {
        value[i] = (fmi2Integer)floor(v[i] + 0.5);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    size_t i;
    double v[PNM_NVR];
    CHECK_CALL("fmi2GetBoolean", GET_PHASES);
    if (check_typed_vrs(inst, "fmi2GetBoolean", vr, nvr, value, PNM_BOOLEAN) != fmi2OK) return fmi2Error;
    if (nvr > PNM_NVR) {
        pnm_log_error(inst, "fmi2GetBoolean: %u values for at most %u variables.", (unsigned)nvr, (unsigned)PNM_NVR);
        return fmi2Error;
    }
    if (typed_values(inst, vr, nvr, v) != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        value[i] = v[i] != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

/* A fixed Integer/Boolean parameter may be set before initialization ends; nothing changes on refusal. */
static fmi2Status set_typed(PnmInstance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                            const double value[])
{
    size_t i;
    for (i = 0; i < nvr; i++) { /* an Integer/Boolean output is computed, never set */
        if (vr[i] < PNM_VR_P || vr[i] >= PNM_VR_HINT) {
            pnm_log_error(inst, "%s: \"%s\" is an output and cannot be set.", function, pnm_variable_names[vr[i]]);
            return fmi2Error;
        }
    }
    if (nvr > 0 && !(inst->s.phase == PNM_INSTANTIATED || inst->s.phase == PNM_INIT_MODE)) {
        pnm_log_error(inst, "%s: the fixed parameter \"%s\" cannot be set after initialization.", function,
                      pnm_variable_names[vr[0]]);
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        inst->s.p[vr[i] - PNM_VR_P] = value[i];
    }
    if (nvr > 0) {
        inst->s.initial_valid = 0;
        inst->s.outputs_valid = 0;
        inst->s.derivatives_valid = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    CHECK_CALL("fmi2GetString", GET_PHASES);
    return no_such_variables(inst, "fmi2GetString", vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    double v[PNM_ARR(PNM_NP)];
    size_t i;
    CHECK_CALL("fmi2SetInteger", SET_PHASES);
    if (check_typed_vrs(inst, "fmi2SetInteger", vr, nvr, value, PNM_INTEGER) != fmi2OK) return fmi2Error;
    if (nvr > PNM_NP) {
        pnm_log_error(inst, "fmi2SetInteger: %u values for at most %u parameters.", (unsigned)nvr, (unsigned)PNM_NP);
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) v[i] = (double)value[i];
    return set_typed(inst, "fmi2SetInteger", vr, nvr, v);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    double v[PNM_ARR(PNM_NP)];
    size_t i;
    CHECK_CALL("fmi2SetBoolean", SET_PHASES);
    if (check_typed_vrs(inst, "fmi2SetBoolean", vr, nvr, value, PNM_BOOLEAN) != fmi2OK) return fmi2Error;
    if (nvr > PNM_NP) {
        pnm_log_error(inst, "fmi2SetBoolean: %u values for at most %u parameters.", (unsigned)nvr, (unsigned)PNM_NP);
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) v[i] = value[i] ? 1.0 : 0.0;
    return set_typed(inst, "fmi2SetBoolean", vr, nvr, v);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    CHECK_CALL("fmi2SetString", SET_PHASES);
    return no_such_variables(inst, "fmi2SetString", vr, nvr, value);
}

/* ------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK_CALL("fmi2GetFMUstate", STATE_PHASES);
    CHECK_NOT_NULL("fmi2GetFMUstate", FMUstate);
    if (*FMUstate == NULL) {
        *FMUstate = (fmi2FMUstate)inst->allocate_memory(1, sizeof(PnmState));
        if (*FMUstate == NULL) {
            pnm_log_error(inst, "fmi2GetFMUstate: out of memory.");
            return fmi2Error;
        }
    }
    memcpy(*FMUstate, &inst->s, sizeof(PnmState));
    return fmi2OK;
}

static fmi2Status check_state(PnmInstance *inst, const char *function, const PnmState *s)
{
    if (strncmp(s->guid, PNM_GUID, PNM_GUID_CAPACITY) != 0) {
        pnm_log_error(inst, "%s: the FMU state belongs to a different model.", function);
        return fmi2Error;
    }
    if (!(s->phase & ALL_PHASES)) {
        pnm_log_error(inst, "%s: the FMU state is corrupt.", function);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    CHECK_CALL("fmi2SetFMUstate", STATE_PHASES);
    CHECK_NOT_NULL("fmi2SetFMUstate", FMUstate);
    if (check_state(inst, "fmi2SetFMUstate", (const PnmState *)FMUstate) != fmi2OK) return fmi2Error;
    memcpy(&inst->s, FMUstate, sizeof(PnmState));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK_CALL("fmi2FreeFMUstate", STATE_PHASES);
    CHECK_NOT_NULL("fmi2FreeFMUstate", FMUstate);
    if (*FMUstate) {
        inst->free_memory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    CHECK_CALL("fmi2SerializedFMUstateSize", STATE_PHASES);
    CHECK_NOT_NULL("fmi2SerializedFMUstateSize", FMUstate);
    CHECK_NOT_NULL("fmi2SerializedFMUstateSize", size);
    *size = SERIAL_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    unsigned long long n = (unsigned long long)sizeof(PnmState);
    CHECK_CALL("fmi2SerializeFMUstate", STATE_PHASES);
    CHECK_NOT_NULL("fmi2SerializeFMUstate", FMUstate);
    CHECK_NOT_NULL("fmi2SerializeFMUstate", serializedState);
    if (size < SERIAL_SIZE) {
        pnm_log_error(inst, "fmi2SerializeFMUstate: the buffer has %u bytes, %u are needed.", (unsigned)size,
                      (unsigned)SERIAL_SIZE);
        return fmi2Error;
    }
    memcpy(serializedState, SERIAL_MAGIC, SERIAL_MAGIC_LEN);
    memcpy(serializedState + SERIAL_MAGIC_LEN, &n, sizeof(n));
    memcpy(serializedState + SERIAL_MAGIC_LEN + sizeof(n), FMUstate, sizeof(PnmState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    unsigned long long n;
    PnmState tmp;
    CHECK_CALL("fmi2DeSerializeFMUstate", STATE_PHASES);
    CHECK_NOT_NULL("fmi2DeSerializeFMUstate", serializedState);
    CHECK_NOT_NULL("fmi2DeSerializeFMUstate", FMUstate);
    if (size != SERIAL_SIZE || memcmp(serializedState, SERIAL_MAGIC, SERIAL_MAGIC_LEN) != 0) {
        pnm_log_error(inst, "fmi2DeSerializeFMUstate: not a serialized state of this FMU (size %u, expected %u).",
                      (unsigned)size, (unsigned)SERIAL_SIZE);
        return fmi2Error;
    }
    memcpy(&n, serializedState + SERIAL_MAGIC_LEN, sizeof(n));
    if (n != (unsigned long long)sizeof(PnmState)) {
        pnm_log_error(inst, "fmi2DeSerializeFMUstate: state size mismatch.");
        return fmi2Error;
    }
    memcpy(&tmp, serializedState + SERIAL_MAGIC_LEN + sizeof(n), sizeof(PnmState));
    if (check_state(inst, "fmi2DeSerializeFMUstate", &tmp) != fmi2OK) return fmi2Error;
    if (*FMUstate == NULL) {
        *FMUstate = (fmi2FMUstate)inst->allocate_memory(1, sizeof(PnmState));
        if (*FMUstate == NULL) {
            pnm_log_error(inst, "fmi2DeSerializeFMUstate: out of memory.");
            return fmi2Error;
        }
    }
    memcpy(*FMUstate, &tmp, sizeof(PnmState));
    return fmi2OK;
}

/* ------------------------------------------------------- unsupported features */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    CHECK_CALL("fmi2GetDirectionalDerivative", ALL_PHASES);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    pnm_log_error(inst, "fmi2GetDirectionalDerivative is not supported (providesDirectionalDerivative=false).");
    return fmi2Error;
}

/* canInterpolateInputs: the order-th time derivative of Real inputs at the communication
 * point; over the next fmi2DoStep the model sees each input's Taylor polynomial (pnm_inputs_at).
 * A derivative stays until it is set again (0 sets it back); fmi2Reset clears them. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    size_t i;
    int k, any = 0;
    if (c != NULL && ((PnmInstance *)c)->model_exchange) {
        pnm_log_error((PnmInstance *)c, "fmi2SetRealInputDerivatives: this instance was instantiated for model "
                      "exchange, whose importer sets the inputs at every time it evaluates (fmi2SetReal).");
        return fmi2Error;
    }
    CHECK_CALL("fmi2SetRealInputDerivatives", PNM_INIT_MODE | PNM_STEP_COMPLETE);
    if (check_vrs(inst, "fmi2SetRealInputDerivatives", vr, nvr, value) != fmi2OK) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    CHECK_NOT_NULL("fmi2SetRealInputDerivatives", order);
    /* check everything first so that a rejected call changes nothing */
    for (i = 0; i < nvr; i++) {
        if (!(vr[i] >= PNM_VR_U && vr[i] < PNM_VR_Y)) {
            pnm_log_error(inst, "fmi2SetRealInputDerivatives: \"%s\" is not a Real input; only the derivatives of "
                          "Real inputs can be set.", pnm_variable_names[vr[i]]);
            return fmi2Error;
        }
        if (order[i] < 1 || order[i] > PNM_MAX_INPUT_ORDER) {
            pnm_log_error(inst, "fmi2SetRealInputDerivatives: order %d of \"%s\" is not supported; this FMU takes "
                          "orders 1 to %d.", (int)order[i], pnm_variable_names[vr[i]], PNM_MAX_INPUT_ORDER);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            pnm_log_error(inst, "fmi2SetRealInputDerivatives: the order-%d derivative of \"%s\" is %g; it must be "
                          "finite.", (int)order[i], pnm_variable_names[vr[i]], value[i]);
            return fmi2Error;
        }
    }
#if PNM_NU > 0
    for (i = 0; i < nvr; i++) {
        inst->s.du[order[i] - 1][vr[i] - PNM_VR_U] = value[i];
    }
    for (k = 0; k < PNM_MAX_INPUT_ORDER; k++) {
        for (i = 0; i < (size_t)PNM_NU; i++) {
            if (inst->s.du[k][i] != 0.0) any = 1;
        }
    }
#endif
    (void)k;
    inst->s.interpolating = any;
    inst->s.outputs_valid = 0;
    inst->s.derivatives_valid = 0;
    inst->s.out_tau = 0.0;
    return fmi2OK;
}

/* maxOutputDerivativeOrder = 1: the first time derivative of Real outputs at the current
 * communication point, dy/dx der(x) + dy/du du of the model (CasADi's forward derivative, no
 * finite differences), the inputs and their derivatives as interpolated at that time. */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    size_t i;
    if (c != NULL && ((PnmInstance *)c)->model_exchange) {
        pnm_log_error((PnmInstance *)c, "fmi2GetRealOutputDerivatives: this instance was instantiated for model "
                      "exchange; output derivatives are a co-simulation function.");
        return fmi2Error;
    }
    CHECK_CALL("fmi2GetRealOutputDerivatives", PNM_STEP_COMPLETE | PNM_STEP_FAILED | PNM_TERMINATED);
    if (check_vrs(inst, "fmi2GetRealOutputDerivatives", vr, nvr, value) != fmi2OK) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    CHECK_NOT_NULL("fmi2GetRealOutputDerivatives", order);
    for (i = 0; i < nvr; i++) {
        if (!(vr[i] >= PNM_VR_Y && vr[i] < PNM_VR_L) || vr_type(vr[i]) != PNM_REAL) {
            pnm_log_error(inst, "fmi2GetRealOutputDerivatives: \"%s\" is not a Real output; only the derivatives "
                          "of Real outputs can be read.", pnm_variable_names[vr[i]]);
            return fmi2Error;
        }
        if (order[i] != 1) {
            pnm_log_error(inst, "fmi2GetRealOutputDerivatives: order %d of \"%s\" is not provided "
                          "(maxOutputDerivativeOrder=1).", (int)order[i], pnm_variable_names[vr[i]]);
            return fmi2Error;
        }
    }
    if (pnm_output_rates(inst) != fmi2OK) return fmi2Error;
#if PNM_NY > 0
    for (i = 0; i < nvr; i++) {
        value[i] = inst->work.dy[vr[i] - PNM_VR_Y];
    }
#endif
    return fmi2OK;
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    PnmState *s;
    double tol;
    if (c != NULL && ((PnmInstance *)c)->model_exchange) {
        pnm_log_error((PnmInstance *)c, "fmi2DoStep: this instance was instantiated for model exchange; "
                      "its importer integrates it (fmi2SetTime, fmi2SetContinuousStates, fmi2GetDerivatives).");
        return fmi2Error;
    }
    CHECK_CALL("fmi2DoStep", PNM_STEP_COMPLETE);
    (void)noSetFMUStatePriorToCurrentPoint;
    s = &inst->s;
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || communicationStepSize < 0.0) {
        pnm_log_error(inst, "fmi2DoStep: invalid arguments currentCommunicationPoint = %g, communicationStepSize = %g.",
                      currentCommunicationPoint, communicationStepSize);
        return fmi2Error;
    }
    tol = 1e-9 * (fabs(s->time) > 1.0 ? fabs(s->time) : 1.0);
    if (fabs(currentCommunicationPoint - s->time) > tol) {
        pnm_log_error(inst, "fmi2DoStep: currentCommunicationPoint = %.17g does not match the FMU time %.17g.",
                      currentCommunicationPoint, s->time);
        return fmi2Error;
    }
    if (s->stop_time_defined && currentCommunicationPoint + communicationStepSize > s->stop_time + tol) {
        pnm_log_error(inst, "fmi2DoStep: the step to t = %.17g goes beyond the stop time %.17g.",
                      currentCommunicationPoint + communicationStepSize, s->stop_time);
        return fmi2Error;
    }
    if (communicationStepSize == 0.0) {
        return fmi2OK;
    }
    return pnm_do_step(inst, s->time, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    CHECK_CALL("fmi2CancelStep", ALL_PHASES);
    pnm_log_error(inst, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending, so there is nothing to cancel.");
    return fmi2Error;
}

#define STATUS_PHASES (PNM_STEP_COMPLETE | PNM_STEP_FAILED | PNM_TERMINATED | PNM_ERROR)

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    CHECK_CALL("fmi2GetStatus", STATUS_PHASES);
    CHECK_NOT_NULL("fmi2GetStatus", value);
    (void)s;
    pnm_log_error(inst, "fmi2GetStatus: no status of this kind (fmi2DoStep is synchronous).");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK_CALL("fmi2GetRealStatus", STATUS_PHASES);
    CHECK_NOT_NULL("fmi2GetRealStatus", value);
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.last_successful_time;
        return fmi2OK;
    }
    pnm_log_error(inst, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is a real status.");
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    CHECK_CALL("fmi2GetIntegerStatus", STATUS_PHASES);
    CHECK_NOT_NULL("fmi2GetIntegerStatus", value);
    (void)s;
    pnm_log_error(inst, "fmi2GetIntegerStatus: there is no integer status.");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK_CALL("fmi2GetBooleanStatus", STATUS_PHASES);
    CHECK_NOT_NULL("fmi2GetBooleanStatus", value);
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the FMU never requests termination */
        return fmi2OK;
    }
    pnm_log_error(inst, "fmi2GetBooleanStatus: only fmi2Terminated is a boolean status.");
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    CHECK_CALL("fmi2GetStringStatus", STATUS_PHASES);
    CHECK_NOT_NULL("fmi2GetStringStatus", value);
    if (s == fmi2PendingStatus) {
        *value = "fmi2DoStep is synchronous: nothing is pending.";
        return fmi2OK;
    }
    pnm_log_error(inst, "fmi2GetStringStatus: only fmi2PendingStatus is a string status.");
    return fmi2Discard;
}

/* ----------------------------------------------------------------- model exchange
 * Compiled when the model header defines PNM_MODEL_EXCHANGE 1 (a co-simulation-only FMU
 * refuses fmi2ModelExchange in fmi2Instantiate and does not export these). The model has no
 * event indicators and no time events: its importer's event iteration settles at once. */
#if PNM_MODEL_EXCHANGE

static fmi2Status check_nx(PnmInstance *inst, const char *function, size_t nx, const void *values)
{
    if (nx != (size_t)PNM_NX) {
        pnm_log_error(inst, "%s: nx = %u, but the model has %u continuous states.", function, (unsigned)nx,
                      (unsigned)PNM_NX);
        return fmi2Error;
    }
    if (nx > 0 && values == NULL) {
        pnm_log_error(inst, "%s: the array of %u values must not be NULL.", function, (unsigned)nx);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    CHECK_CALL("fmi2EnterEventMode", ME_PHASES);
    inst->s.phase = PNM_EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    CHECK_CALL("fmi2NewDiscreteStates", PNM_EVENT_MODE);
    CHECK_NOT_NULL("fmi2NewDiscreteStates", eventInfo);
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    CHECK_CALL("fmi2EnterContinuousTimeMode", PNM_EVENT_MODE);
    inst->s.phase = PNM_CONT_MODE;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    CHECK_CALL("fmi2CompletedIntegratorStep", PNM_CONT_MODE);
    CHECK_NOT_NULL("fmi2CompletedIntegratorStep", enterEventMode);
    CHECK_NOT_NULL("fmi2CompletedIntegratorStep", terminateSimulation);
    (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    inst->s.last_successful_time = inst->s.time;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    CHECK_CALL("fmi2SetTime", ME_PHASES);
    if (!isfinite(time)) {
        pnm_log_error(inst, "fmi2SetTime: time = %g is not finite.", time);
        return fmi2Error;
    }
    inst->s.time = time;
    inst->s.outputs_valid = 0;
    inst->s.derivatives_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    size_t i;
    CHECK_CALL("fmi2SetContinuousStates", PNM_CONT_MODE);
    if (check_nx(inst, "fmi2SetContinuousStates", nx, x) != fmi2OK) return fmi2Error;
    for (i = 0; i < nx; i++) {
        if (!isfinite(x[i])) {
            pnm_log_error(inst, "fmi2SetContinuousStates: the state \"%s\" would be %g at t = %.17g.",
                          pnm_variable_names[PNM_VR_X + (unsigned)i], x[i], inst->s.time);
            return fmi2Error;
        }
    }
#if PNM_NX > 0
    memcpy(inst->s.x, x, nx * sizeof(double));
#endif
    inst->s.outputs_valid = 0;
    inst->s.derivatives_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    size_t i;
    CHECK_CALL("fmi2GetDerivatives", ME_PHASES | PNM_TERMINATED | PNM_ERROR);
    if (check_nx(inst, "fmi2GetDerivatives", nx, derivatives) != fmi2OK) return fmi2Error;
    if (pnm_update_derivatives(inst) != fmi2OK) return fmi2Error;
    for (i = 0; i < nx; i++) {
        if (!isfinite(inst->s.dx[i])) {
            pnm_log_error(inst, "The derivative of \"%s\" is %g at t = %.17g.",
                          pnm_variable_names[PNM_VR_X + (unsigned)i], inst->s.dx[i], inst->s.time);
            return fmi2Error;
        }
        derivatives[i] = inst->s.dx[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    CHECK_CALL("fmi2GetEventIndicators", ME_PHASES | PNM_TERMINATED | PNM_ERROR);
    (void)eventIndicators;
    if (ni != 0) {
        pnm_log_error(inst, "fmi2GetEventIndicators: ni = %u, but the model has no event indicators.", (unsigned)ni);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    CHECK_CALL("fmi2GetContinuousStates", ME_PHASES | PNM_TERMINATED | PNM_ERROR);
    if (check_nx(inst, "fmi2GetContinuousStates", nx, x) != fmi2OK) return fmi2Error;
#if PNM_NX > 0
    memcpy(x, inst->s.x, nx * sizeof(double));
#endif
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    size_t i;
    CHECK_CALL("fmi2GetNominalsOfContinuousStates", PNM_INSTANTIATED | ME_PHASES | PNM_TERMINATED | PNM_ERROR);
    if (check_nx(inst, "fmi2GetNominalsOfContinuousStates", nx, x_nominal) != fmi2OK) return fmi2Error;
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

#endif /* PNM_MODEL_EXCHANGE */
