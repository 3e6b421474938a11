/*
 * pyneuromech FMI 3.0 runtime: the FMI 3.0 co-simulation entry points.
 *
 * Design: this file is a thin FMI 3.0 face on the FMI 2.0 runtime, so both versions of
 * an FMU have one implementation of the calling sequence, the argument checks, the RK4
 * solver and the FMU state, and give the same numbers bit for bit.
 *
 *   - pnm_fmi2.c is compiled into this translation unit (#include below) with its entry
 *     points renamed from fmi2X to pnm_fmi2X.  fmpy's fmi2Functions.h defines FMI2_Export
 *     unconditionally (so -DFMI2_Export= cannot hide them), but it builds every function
 *     name with the macro fmi2FullName, which is redefined here after the header.  With
 *     -fvisibility=hidden the pnm_fmi2X functions stay internal: the shared library
 *     exports only the fmi3X functions declared by fmi3Functions.h.  A build from
 *     sources/buildDescription.xml therefore compiles pnm_fmi3.c but not pnm_fmi2.c.
 *   - An fmi3Instance is a Pnm3Instance (plain data): the FMI 2.0 instance, the FMI 3.0
 *     logMessage callback with its instanceEnvironment, and a scratch buffer for the
 *     conversion of Booleans (fmi3Boolean is a 1-byte bool, fmi2Boolean an int).
 *   - The FMI 2.0 instance logs through an fmi2CallbackLogger adapter.  The FMI 2.0
 *     runtime escapes '%' as "%%" (an FMI 2.0 logger treats its message as a format
 *     string); the adapter unescapes it, since fmi3LogMessageCallback takes a plain
 *     message, and names the FMI 3.0 function where a message names an FMI 2.0 one
 *     ("fmi2DoStep must not be called ..." -> "fmi3DoStep must not be called ...").
 *     Log categories and their switches are those of the FMI 2.0 runtime
 *     (fmi3SetDebugLogging is fmi2SetDebugLogging).
 *   - Calling-sequence and argument checks: those of the FMI 2.0 runtime (its phases
 *     map one to one onto FMI 3.0's Instantiated, Initialization Mode, Step Mode,
 *     Terminated and the error state), plus the FMI 3.0 ones: nValues == nValueReferences
 *     (every variable is a scalar), the output arguments of fmi3DoStep, the
 *     instantiation arguments this FMU cannot honour (eventModeUsed, required
 *     intermediate variables).
 *   - Model exchange (built with PNM_MODEL_EXCHANGE, fmi_type "me" or "me_cs"): the FMI 3.0
 *     model-exchange functions are the FMI 2.0 runtime's (fmi3UpdateDiscreteStates is
 *     fmi2NewDiscreteStates, fmi3GetContinuousStateDerivatives fmi2GetDerivatives), with
 *     fmi3Boolean <-> fmi2Boolean conversions; no event indicators, no time events. A
 *     co-simulation-only build refuses fmi3InstantiateModelExchange, and vice versa.
 *   - The FMU has no co-simulation event mode, clocks, scheduled execution or
 *     variables of the types Float32, Int8..UInt64 (except Int32), String and Binary.
 *     The functions for them exist (FMI 3.0 requires every function to be exported, and
 *     importers such as fmpy bind all of them) and return fmi3Error after logging
 *     "<function>: not supported by this FMU (...)" under logStatusError; a getter or
 *     setter with no value references does nothing and returns fmi3OK.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* the FMI 2.0 entry points of pnm_fmi2.c become pnm_fmi2X (internal, see above) */
#undef fmi2FullName
#define fmi2FullName(name) pnm_##name
#include "pnm_fmi2.c"

#include "fmi3Functions.h"

/* fmi3Int32 arrays are passed to fmi2GetInteger / fmi2SetInteger as they are */
typedef char pnm_fmi2Integer_is_fmi3Int32[(sizeof(fmi2Integer) == sizeof(fmi3Int32)) ? 1 : -1];

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message; /* may be NULL: no logging */
} Pnm3LogTarget;

typedef struct {
    Pnm3LogTarget log;              /* the componentEnvironment of the FMI 2.0 instance */
    fmi2CallbackFunctions functions;
    PnmInstance *inner;             /* the FMI 2.0 instance (pnm_fmi2.c) */
    fmi2Boolean booleans[PNM_NVR];  /* fmi3Boolean <-> fmi2Boolean conversion */
} Pnm3Instance;

/* ------------------------------------------------------------------------ logging */

/* FMI 2.0 names in messages of the FMI 2.0 runtime and the FMI 3.0 functions that call them
 * (the first entry that matches at a position is used: a longer text comes before its prefixes) */
static const char *const renamed[][2] = {
    {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2EnterInitializationMode", "fmi3EnterInitializationMode"},
    {"fmi2ExitInitializationMode", "fmi3ExitInitializationMode"},
    {"fmi2Terminate", "fmi3Terminate"},
    {"fmi2Reset", "fmi3Reset"},
    {"fmi2FreeInstance", "fmi3FreeInstance"},
    {"fmi2SetDebugLogging", "fmi3SetDebugLogging"},
    {"fmi2Instantiate", "fmi3InstantiateCoSimulation"},
    {"fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives"}, /* before fmi2GetReal, its prefix */
    {"fmi2GetReal", "fmi3GetFloat64"},
    {"fmi2SetReal", "fmi3SetFloat64"},
    {"fmi2GetInteger", "fmi3GetInt32"},
    {"fmi2SetInteger", "fmi3SetInt32"},
    {"fmi2GetBoolean", "fmi3GetBoolean"},
    {"fmi2SetBoolean", "fmi3SetBoolean"},
    {"fmi2GetString", "fmi3GetString"},
    {"fmi2SetString", "fmi3SetString"},
    {"fmi2DoStep", "fmi3DoStep"},
    {"fmi2EnterEventMode", "fmi3EnterEventMode"},
    {"fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"},
    {"fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode"},
    {"fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep"},
    {"fmi2SetTime", "fmi3SetTime"},
    {"fmi2SetContinuousStates", "fmi3SetContinuousStates"},
    {"fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"},
    {"fmi2GetEventIndicators", "fmi3GetEventIndicators"},
    {"fmi2GetContinuousStates", "fmi3GetContinuousStates"},
    {"fmi2GetNominalsOfContinuousStates", "fmi3GetNominalsOfContinuousStates"},
    {"fmi2GetFMUstate", "fmi3GetFMUState"},
    {"fmi2SetFMUstate", "fmi3SetFMUState"},
    {"fmi2FreeFMUstate", "fmi3FreeFMUState"},
    {"fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"},
    {"fmi2SerializeFMUstate", "fmi3SerializeFMUState"},
    {"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"},
    {"a Real variable", "a Float64 variable"},
    {"an Integer variable", "an Int32 variable"},
    {"an Integer", "an Int32"},
};

static fmi3Status fmi3_status(fmi2Status status)
{
    switch (status) {
    case fmi2OK: return fmi3OK;
    case fmi2Warning: return fmi3Warning;
    case fmi2Discard: return fmi3Discard;
    case fmi2Error: return fmi3Error;
    case fmi2Fatal: return fmi3Fatal;
    default: return fmi3Error; /* fmi2Pending: never returned by this runtime */
    }
}

/* The fmi2CallbackLogger of the FMI 2.0 instance: unescape "%%", rename FMI 2.0 functions,
 * forward to the FMI 3.0 callback. */
static void log_adapter(fmi2ComponentEnvironment environment, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    const Pnm3LogTarget *target = (const Pnm3LogTarget *)environment;
    char out[2048];
    size_t i = 0, j = 0, k, n;
    (void)instanceName; /* FMI 3.0 messages carry no instance name: the environment identifies it */

    if (!target || !target->log_message || !message) {
        return;
    }
    while (message[i] != '\0' && j + 1 < sizeof(out)) {
        if (message[i] == '%' && message[i + 1] == '%') {
            out[j++] = '%';
            i += 2;
            continue;
        }
        for (k = 0; k < sizeof(renamed) / sizeof(renamed[0]); k++) {
            n = strlen(renamed[k][0]);
            if (strncmp(message + i, renamed[k][0], n) == 0) {
                break;
            }
        }
        if (k < sizeof(renamed) / sizeof(renamed[0])) {
            const char *to = renamed[k][1];
            size_t m = strlen(to);
            if (j + m + 1 >= sizeof(out)) {
                break;
            }
            memcpy(out + j, to, m);
            j += m;
            i += n;
            continue;
        }
        out[j++] = message[i++];
    }
    out[j] = '\0';
    target->log_message(target->environment, fmi3_status(status), category ? category : "logAll", out);
}

/* Log under logStatusError through the FMI 2.0 instance (its categories, '%' escaped). */
#define log3_error(w, ...) pnm_log((w)->inner, fmi2Error, "logStatusError", __VA_ARGS__)

/* Log before an instance exists (instantiation refused). */
static void log3_direct(fmi3LogMessageCallback log_message, fmi3InstanceEnvironment environment,
                        const char *message)
{
    if (log_message) {
        log_message(environment, fmi3Error, "logStatusError", message);
    }
}

#define W3(instance) ((Pnm3Instance *)(instance))

/* Functions of FMI 3.0 features this FMU does not have. */
static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *why)
{
    if (!instance) {
        return fmi3Error;
    }
    log3_error(W3(instance), "%s: not supported by this FMU (%s).", function, why);
    return fmi3Error;
}

/* FMI 3.0 getters and setters: one value per value reference (all variables are scalars). */
static int wrong_count(Pnm3Instance *w, const char *function, size_t nvr, size_t nValues)
{
    if (nValues != nvr) {
        log3_error(w, "%s: nValues = %u for %u value references (every variable of this FMU is a scalar).",
                   function, (unsigned)nValues, (unsigned)nvr);
        return 1;
    }
    return 0;
}

/* A getter or setter of a type this FMU has no variables of. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, const fmi3ValueReference vr[],
                               size_t nvr)
{
    if (!instance) {
        return fmi3Error;
    }
    if (nvr == 0) {
        return fmi3OK;
    }
    log3_error(W3(instance), "%s: not supported by this FMU (it has no variables of this type; value reference %u).",
               function, vr ? (unsigned)vr[0] : 0u);
    return fmi3Error;
}

#define CHECK_INSTANCE3(instance) \
    if (!(instance)) return fmi3Error

/* ------------------------------------------------------------ common functions */

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SetDebugLogging(W3(instance)->inner, loggingOn ? fmi2True : fmi2False, nCategories,
                                           categories));
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    log3_direct(logMessage, instanceEnvironment,
                "fmi3InstantiateScheduledExecution: not supported by this FMU (no scheduled execution).");
    return NULL;
}

static void *allocate_memory(size_t nobj, size_t size)
{
    return calloc(nobj, size);
}

/* An instance of either interface: the FMI 2.0 instance of fmuType behind a Pnm3Instance.
 * `function` names the fmi3Instantiate* function in messages. */
static fmi3Instance instantiate3(const char *function, fmi2Type fmuType, fmi3String instanceName,
                                 fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
                                 fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                 fmi3LogMessageCallback logMessage)
{
    Pnm3Instance *w;
    char message[200];
    const int supported = fmuType == fmi2CoSimulation ? PNM_CO_SIMULATION : PNM_MODEL_EXCHANGE;

    if (!supported) {
        snprintf(message, sizeof(message), "%s: not supported by this FMU (%s only).", function,
                 PNM_CO_SIMULATION ? "co-simulation" : "model exchange");
        log3_direct(logMessage, instanceEnvironment, message);
        return NULL;
    }
    if (!instanceName || instanceName[0] == '\0') {
        snprintf(message, sizeof(message), "%s: instanceName must be a non-empty string.", function);
        log3_direct(logMessage, instanceEnvironment, message);
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, PNM_GUID) != 0) {
        snprintf(message, sizeof(message), "%s: the instantiationToken does not match the one of this binary.",
                 function);
        log3_direct(logMessage, instanceEnvironment, message);
        return NULL;
    }
    w = (Pnm3Instance *)calloc(1, sizeof(Pnm3Instance));
    if (!w) {
        snprintf(message, sizeof(message), "%s: out of memory.", function);
        log3_direct(logMessage, instanceEnvironment, message);
        return NULL;
    }
    w->log.environment = instanceEnvironment;
    w->log.log_message = logMessage;
    w->functions.logger = log_adapter;
    w->functions.allocateMemory = allocate_memory;
    w->functions.freeMemory = free;
    w->functions.stepFinished = NULL;
    w->functions.componentEnvironment = &w->log;
    w->inner = (PnmInstance *)fmi2Instantiate(instanceName, fmuType, instantiationToken, resourcePath,
                                              &w->functions, visible ? fmi2True : fmi2False,
                                              loggingOn ? fmi2True : fmi2False);
    if (!w->inner) { /* already logged */
        free(w);
        return NULL;
    }
    return (fmi3Instance)w;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    return instantiate3("fmi3InstantiateModelExchange", fmi2ModelExchange, instanceName, instantiationToken,
                        resourcePath, visible, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)earlyReturnAllowed; /* allowed: fmi3DoStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate="false" */

    if (PNM_CO_SIMULATION && eventModeUsed) {
        log3_direct(logMessage, instanceEnvironment,
                    "fmi3InstantiateCoSimulation: eventModeUsed = true is not supported by this FMU "
                    "(hasEventMode=\"false\").");
        return NULL;
    }
    if (PNM_CO_SIMULATION && nRequiredIntermediateVariables != 0) {
        log3_direct(logMessage, instanceEnvironment,
                    "fmi3InstantiateCoSimulation: required intermediate variables are not supported by this FMU "
                    "(providesIntermediateUpdate=\"false\").");
        return NULL;
    }
    return instantiate3("fmi3InstantiateCoSimulation", fmi2CoSimulation, instanceName, instantiationToken,
                        resourcePath, visible, loggingOn, instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance)
{
    if (!instance) {
        return;
    }
    fmi2FreeInstance(W3(instance)->inner);
    free(instance);
}

/* ------------------------------------------- initialization, termination, reset */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    fmi2Status status;
    CHECK_INSTANCE3(instance);
    status = fmi2SetupExperiment(W3(instance)->inner, toleranceDefined ? fmi2True : fmi2False, tolerance, startTime,
                                 stopTimeDefined ? fmi2True : fmi2False, stopTime);
    if (status != fmi2OK) {
        return fmi3_status(status);
    }
    return fmi3_status(fmi2EnterInitializationMode(W3(instance)->inner));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2ExitInitializationMode(W3(instance)->inner));
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2Terminate(W3(instance)->inner));
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2Reset(W3(instance)->inner));
}

/* --------------------------------------------------- Float64, Int32, Boolean values */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    CHECK_INSTANCE3(instance);
    if (wrong_count(W3(instance), "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return fmi3_status(fmi2GetReal(W3(instance)->inner, valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    CHECK_INSTANCE3(instance);
    if (wrong_count(W3(instance), "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return fmi3_status(fmi2SetReal(W3(instance)->inner, valueReferences, nValueReferences, values));
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    CHECK_INSTANCE3(instance);
    if (wrong_count(W3(instance), "fmi3GetInt32", nValueReferences, nValues)) return fmi3Error;
    return fmi3_status(fmi2GetInteger(W3(instance)->inner, valueReferences, nValueReferences, (fmi2Integer *)values));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    CHECK_INSTANCE3(instance);
    if (wrong_count(W3(instance), "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    return fmi3_status(fmi2SetInteger(W3(instance)->inner, valueReferences, nValueReferences,
                                      (const fmi2Integer *)values));
}

/* Booleans go through the instance's fmi2Boolean buffer: at most PNM_NVR values per call
 * (as fmi2GetBoolean / fmi2SetBoolean of the FMI 2.0 runtime take). */
static int too_many_booleans(Pnm3Instance *w, const char *function, size_t nvr)
{
    if (nvr > PNM_NVR) {
        log3_error(w, "%s: %u values for at most %u variables.", function, (unsigned)nvr, (unsigned)PNM_NVR);
        return 1;
    }
    return 0;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    Pnm3Instance *w = W3(instance);
    fmi2Status status;
    size_t i;
    CHECK_INSTANCE3(instance);
    if (wrong_count(w, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (too_many_booleans(w, "fmi3GetBoolean", nValueReferences)) return fmi3Error;
    if (nValueReferences > 0 && null_argument(w->inner, "fmi3GetBoolean", "values", values)) return fmi3Error;
    status = fmi2GetBoolean(w->inner, valueReferences, nValueReferences, w->booleans);
    if (status == fmi2OK || status == fmi2Warning) {
        for (i = 0; i < nValueReferences; i++) {
            values[i] = w->booleans[i] != fmi2False;
        }
    }
    return fmi3_status(status);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    Pnm3Instance *w = W3(instance);
    size_t i;
    CHECK_INSTANCE3(instance);
    if (wrong_count(w, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (too_many_booleans(w, "fmi3SetBoolean", nValueReferences)) return fmi3Error;
    if (nValueReferences > 0 && null_argument(w->inner, "fmi3SetBoolean", "values", values)) return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        w->booleans[i] = values[i] ? fmi2True : fmi2False;
    }
    return fmi3_status(fmi2SetBoolean(w->inner, valueReferences, nValueReferences, w->booleans));
}

/* ------------------------------------------- values of types this FMU does not have */

#define NO_VARIABLES_GET(function, ctype) \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        ctype values[], size_t nValues) \
    { \
        (void)values; (void)nValues; \
        return no_variables(instance, #function, valueReferences, nValueReferences); \
    }
#define NO_VARIABLES_SET(function, ctype) \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        const ctype values[], size_t nValues) \
    { \
        (void)values; (void)nValues; \
        return no_variables(instance, #function, valueReferences, nValueReferences); \
    }

NO_VARIABLES_GET(fmi3GetFloat32, fmi3Float32)
NO_VARIABLES_GET(fmi3GetInt8, fmi3Int8)
NO_VARIABLES_GET(fmi3GetUInt8, fmi3UInt8)
NO_VARIABLES_GET(fmi3GetInt16, fmi3Int16)
NO_VARIABLES_GET(fmi3GetUInt16, fmi3UInt16)
NO_VARIABLES_GET(fmi3GetUInt32, fmi3UInt32)
NO_VARIABLES_GET(fmi3GetInt64, fmi3Int64)
NO_VARIABLES_GET(fmi3GetUInt64, fmi3UInt64)
NO_VARIABLES_GET(fmi3GetString, fmi3String)
NO_VARIABLES_SET(fmi3SetFloat32, fmi3Float32)
NO_VARIABLES_SET(fmi3SetInt8, fmi3Int8)
NO_VARIABLES_SET(fmi3SetUInt8, fmi3UInt8)
NO_VARIABLES_SET(fmi3SetInt16, fmi3Int16)
NO_VARIABLES_SET(fmi3SetUInt16, fmi3UInt16)
NO_VARIABLES_SET(fmi3SetUInt32, fmi3UInt32)
NO_VARIABLES_SET(fmi3SetInt64, fmi3Int64)
NO_VARIABLES_SET(fmi3SetUInt64, fmi3UInt64)
NO_VARIABLES_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3GetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3SetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, "fmi3GetClock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    (void)values;
    return no_variables(instance, "fmi3SetClock", valueReferences, nValueReferences);
}

/* ------------------------------------------------------- variable dependencies */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "the dependencies are in the ModelStructure of modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "the dependencies are in the ModelStructure of modelDescription.xml");
}

/* ------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2GetFMUstate(W3(instance)->inner, FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SetFMUstate(W3(instance)->inner, FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2FreeFMUstate(W3(instance)->inner, FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SerializedFMUstateSize(W3(instance)->inner, FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SerializeFMUstate(W3(instance)->inner, FMUState, (fmi2Byte *)serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2DeSerializeFMUstate(W3(instance)->inner, (const fmi2Byte *)serializedState, size,
                                               FMUState));
}

/* ---------------------------------------------------------- partial derivatives */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=\"false\"");
}

/* -------------------------------------------- configuration mode, clocks, events */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterConfigurationMode", "no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3ExitConfigurationMode", "no structural parameters");
}

#define NO_CLOCKS "no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates=\"false\"");
}

/* ------------------------------------------------------------------- model exchange */

#if PNM_MODEL_EXCHANGE

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2EnterEventMode(W3(instance)->inner));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    Pnm3Instance *w = W3(instance);
    fmi2EventInfo info;
    fmi2Status status;
    CHECK_INSTANCE3(instance);
    if (null_argument(w->inner, "fmi3UpdateDiscreteStates", "discreteStatesNeedUpdate", discreteStatesNeedUpdate) ||
        null_argument(w->inner, "fmi3UpdateDiscreteStates", "terminateSimulation", terminateSimulation) ||
        null_argument(w->inner, "fmi3UpdateDiscreteStates", "nominalsOfContinuousStatesChanged",
                      nominalsOfContinuousStatesChanged) ||
        null_argument(w->inner, "fmi3UpdateDiscreteStates", "valuesOfContinuousStatesChanged",
                      valuesOfContinuousStatesChanged) ||
        null_argument(w->inner, "fmi3UpdateDiscreteStates", "nextEventTimeDefined", nextEventTimeDefined) ||
        null_argument(w->inner, "fmi3UpdateDiscreteStates", "nextEventTime", nextEventTime)) {
        return fmi3Error;
    }
    memset(&info, 0, sizeof(info));
    status = fmi2NewDiscreteStates(w->inner, &info);
    if (status == fmi2OK || status == fmi2Warning) {
        *discreteStatesNeedUpdate = info.newDiscreteStatesNeeded != fmi2False;
        *terminateSimulation = info.terminateSimulation != fmi2False;
        *nominalsOfContinuousStatesChanged = info.nominalsOfContinuousStatesChanged != fmi2False;
        *valuesOfContinuousStatesChanged = info.valuesOfContinuousStatesChanged != fmi2False;
        *nextEventTimeDefined = info.nextEventTimeDefined != fmi2False;
        *nextEventTime = info.nextEventTime;
    }
    return fmi3_status(status);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2EnterContinuousTimeMode(W3(instance)->inner));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    Pnm3Instance *w = W3(instance);
    fmi2Boolean enter = fmi2False, terminate = fmi2False;
    fmi2Status status;
    CHECK_INSTANCE3(instance);
    if (null_argument(w->inner, "fmi3CompletedIntegratorStep", "enterEventMode", enterEventMode) ||
        null_argument(w->inner, "fmi3CompletedIntegratorStep", "terminateSimulation", terminateSimulation)) {
        return fmi3Error;
    }
    status = fmi2CompletedIntegratorStep(w->inner, noSetFMUStatePriorToCurrentPoint ? fmi2True : fmi2False,
                                         &enter, &terminate);
    if (status == fmi2OK || status == fmi2Warning) {
        *enterEventMode = enter != fmi2False;
        *terminateSimulation = terminate != fmi2False;
    }
    return fmi3_status(status);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SetTime(W3(instance)->inner, time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2SetContinuousStates(W3(instance)->inner, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2GetDerivatives(W3(instance)->inner, derivatives, nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2GetEventIndicators(W3(instance)->inner, eventIndicators, nEventIndicators));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2GetContinuousStates(W3(instance)->inner, continuousStates, nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    CHECK_INSTANCE3(instance);
    return fmi3_status(fmi2GetNominalsOfContinuousStates(W3(instance)->inner, nominals, nContinuousStates));
}

/* The counts FMI 3.0 lets an importer ask for (they may change with structural parameters;
 * this FMU has none): PNM_NX states, no event indicators. */
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    CHECK_INSTANCE3(instance);
    if (null_argument(W3(instance)->inner, "fmi3GetNumberOfEventIndicators", "nEventIndicators", nEventIndicators))
        return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    CHECK_INSTANCE3(instance);
    if (null_argument(W3(instance)->inner, "fmi3GetNumberOfContinuousStates", "nContinuousStates",
                      nContinuousStates))
        return fmi3Error;
    *nContinuousStates = (size_t)PNM_NX;
    return fmi3OK;
}

#else /* co-simulation only: the functions exist (fmpy binds them all) and refuse */

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterEventMode", "hasEventMode=\"false\"");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", "hasEventMode=\"false\"");
}

#define NO_ME "co-simulation only"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NO_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return unsupported(instance, "fmi3SetTime", NO_ME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates", NO_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NO_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators; (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators", NO_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates", NO_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NO_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NO_ME);
}

#endif /* PNM_MODEL_EXCHANGE */

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterStepMode",
                       "no event mode: after fmi3ExitInitializationMode the FMU is in step mode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    Pnm3Instance *w = W3(instance);
    CHECK_INSTANCE3(instance);
    if (wrong_count(w, "fmi3GetOutputDerivatives", nValueReferences, nValues)) return fmi3Error;
    /* fmi3Int32 is the int of fmi2Integer */
    return fmi3_status(fmi2GetRealOutputDerivatives(w->inner, valueReferences, nValueReferences,
                                                    (const fmi2Integer *)orders, values));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    Pnm3Instance *w = W3(instance);
    fmi2Status status;
    CHECK_INSTANCE3(instance);
    if (null_argument(w->inner, "fmi3DoStep", "eventHandlingNeeded", eventHandlingNeeded) ||
        null_argument(w->inner, "fmi3DoStep", "terminateSimulation", terminateSimulation) ||
        null_argument(w->inner, "fmi3DoStep", "earlyReturn", earlyReturn) ||
        null_argument(w->inner, "fmi3DoStep", "lastSuccessfulTime", lastSuccessfulTime)) {
        return fmi3Error;
    }
    status = fmi2DoStep(w->inner, currentCommunicationPoint, communicationStepSize,
                        noSetFMUStatePriorToCurrentPoint ? fmi2True : fmi2False);
    *eventHandlingNeeded = false; /* no events */
    *terminateSimulation = false; /* the FMU never asks to stop */
    *earlyReturn = false;         /* and never returns early */
    /* the time reached: the end of the step, or where a failed step started */
    *lastSuccessfulTime = status == fmi2OK ? w->inner->s.time : w->inner->s.last_successful_time;
    return fmi3_status(status);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", "no scheduled execution");
}
