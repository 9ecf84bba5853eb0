/* The FMI 2.0 co-simulation functions of a pneumatic_suspension FMU.
 *
 * Each function hands its arguments, pointers as addresses, to one Python function
 * (pneumatic_suspension.fmi.binding.dispatch), which checks the call against FMI 2's
 * call sequence, does the work and returns the status; it reads and writes the
 * master's arrays itself (ctypes). Nothing here knows the model.
 *
 * Why a binary of our own (not PythonFMU's): a Python exception in PythonFMU 0.7's
 * binary releases the instance's objects and returns fmi2Fatal, so the next call uses
 * freed memory and the host dies; here a call cannot raise (dispatch catches all).
 *
 * Python is the host's: its functions are looked up in the process (a Python host:
 * FMPy, libcosimpy), never linked, so one binary serves any CPython 3 (all the
 * functions used are in its stable ABI). In a host that is not Python, preload
 * Python's shared library (LD_PRELOAD=libpython3.X.so): it is then started here.
 *
 * Compiled by pneumatic_suspension.fmi.build for each FMU (cc -shared), with
 * INSTALL_HINT, the sentence that says where to get the package, in install_hint.h.
 */
#include <dlfcn.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "install_hint.h"

#define EXPORT __attribute__((visibility("default")))

/* -- FMI 2.0's types (fmi2TypesPlatform.h, fmi2FunctionTypes.h), as the standard fixes them */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated
} fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* -- The Python functions used, looked up in the process (the stable ABI's) */
typedef struct _object PyObject;
typedef int PyGILState_STATE;
static struct {
    int (*Py_IsInitialized)(void);
    void (*Py_InitializeEx)(int);
    void *(*PyEval_SaveThread)(void);
    PyGILState_STATE (*PyGILState_Ensure)(void);
    void (*PyGILState_Release)(PyGILState_STATE);
    PyObject *(*PyImport_ImportModule)(const char *);
    PyObject *(*PyObject_GetAttrString)(PyObject *, const char *);
    PyObject *(*PyObject_CallFunction)(PyObject *, const char *, ...);
    PyObject *(*PyObject_Str)(PyObject *);
    const char *(*PyUnicode_AsUTF8)(PyObject *);
    long (*PyLong_AsLong)(PyObject *);
    PyObject *(*PyErr_Occurred)(void);
    void (*PyErr_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*PyErr_Clear)(void);
    void (*Py_DecRef)(PyObject *);
} py;
static const char *const PY_NAMES[] = {
    "Py_IsInitialized", "Py_InitializeEx", "PyEval_SaveThread", "PyGILState_Ensure",
    "PyGILState_Release", "PyImport_ImportModule", "PyObject_GetAttrString",
    "PyObject_CallFunction", "PyObject_Str", "PyUnicode_AsUTF8", "PyLong_AsLong",
    "PyErr_Occurred", "PyErr_Fetch", "PyErr_Clear", "Py_DecRef"};

static PyObject *dispatch;            /* binding.dispatch, once imported */

/* One instance: what the logger needs, and Python's handle of its instance. */
typedef struct {
    fmi2CallbackFunctions functions;
    char *name;
    long handle;
} Component;

/* The master's logger, with the message as one argument (never a format of its own). */
EXPORT void pneumatic_log(void *component, int status, const char *category,
                          const char *message) {
    Component *c = component;
    if (c != NULL && c->functions.logger != NULL)
        c->functions.logger(c->functions.componentEnvironment, c->name, (fmi2Status)status,
                            category, "%s", message);
}

/* A sentence of the Python error set now (cleared), into buffer. */
static void take_python_error(char *buffer, size_t size) {
    PyObject *type = NULL, *value = NULL, *traceback = NULL, *text = NULL;
    const char *utf8 = NULL;
    py.PyErr_Fetch(&type, &value, &traceback);
    if (value != NULL) text = py.PyObject_Str(value);
    if (text != NULL) utf8 = py.PyUnicode_AsUTF8(text);
    strncpy(buffer, utf8 != NULL ? utf8 : "an error without a message", size - 1);
    buffer[size - 1] = '\0';
    if (text != NULL) py.Py_DecRef(text);
    if (type != NULL) py.Py_DecRef(type);
    if (value != NULL) py.Py_DecRef(value);
    if (traceback != NULL) py.Py_DecRef(traceback);
    py.PyErr_Clear();
}

/* Python's functions found in the process, Python started if it was not: NULL, or why not. */
static const char *find_python(void) {
    void **slots = (void **)&py;
    size_t i;
    if (py.Py_DecRef != NULL) return NULL;
    for (i = 0; i < sizeof PY_NAMES / sizeof PY_NAMES[0]; i++) {
        slots[i] = dlsym(RTLD_DEFAULT, PY_NAMES[i]);
        if (slots[i] == NULL) {
            memset(&py, 0, sizeof py);
            return "this FMU runs in its host's Python (FMPy, libcosimpy, ...), and this "
                   "process has no Python: load it from Python, or preload Python's shared "
                   "library (LD_PRELOAD=libpython3.X.so)";
        }
    }
    if (!py.Py_IsInitialized()) {
        py.Py_InitializeEx(0);
        py.PyEval_SaveThread();   /* the GIL released: each call below takes it */
    }
    return NULL;
}

/* binding.dispatch imported (the GIL held): NULL, or why not, into buffer. */
static const char *import_dispatch(char *buffer, size_t size) {
    PyObject *module;
    size_t used;
    if (dispatch != NULL) return NULL;
    module = py.PyImport_ImportModule("pneumatic_suspension.fmi.binding");
    if (module != NULL) {
        dispatch = py.PyObject_GetAttrString(module, "dispatch");
        py.Py_DecRef(module);
    }
    if (dispatch != NULL) return NULL;
    strncpy(buffer, "this FMU runs the Python package pneumatic_suspension in its host's "
                    "Python, which cannot import it (", size - 1);
    buffer[size - 1] = '\0';
    used = strlen(buffer);
    take_python_error(buffer + used, size - used);
    used = strlen(buffer);
    strncat(buffer, "): " INSTALL_HINT, size - used - 1);
    return buffer;
}

/* dispatch(handle, function, (a, b, c, x, y)) with the GIL held: its status, never a raise.
 * Every FMI function's arguments fit three integers (pointers as addresses) and two reals. */
static fmi2Status call(Component *c, const char *function, long long a, long long b,
                       long long d, double x, double y) {
    PyGILState_STATE gil;
    PyObject *result;
    long status = fmi2Error;
    char why[1024];
    if (c == NULL) return fmi2Error;    /* no instance: nothing to log to */
    gil = py.PyGILState_Ensure();
    result = py.PyObject_CallFunction(dispatch, "ls(LLLdd)", c->handle, function, a, b, d, x, y);
    if (result != NULL) {
        status = py.PyLong_AsLong(result);
        py.Py_DecRef(result);
    }
    if (py.PyErr_Occurred() != NULL) {   /* dispatch catches everything: this is a defect */
        take_python_error(why, sizeof why);
        pneumatic_log(c, fmi2Error, "logStatusError", why);
        status = fmi2Error;
    }
    py.PyGILState_Release(gil);
    return (fmi2Status)status;
}

#define ADDRESS(pointer) ((long long)(intptr_t)(pointer))

/* -- Common functions ------------------------------------------------------------------- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    Component *c;
    const char *problem;
    char why[2048];
    PyGILState_STATE gil;
    PyObject *result;
    if (functions == NULL) return NULL;
    c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->functions = *functions;
    c->name = strdup(instanceName != NULL ? instanceName : "");
    problem = find_python();
    if (problem != NULL) {
        /* An error is logged whatever loggingOn says: it is the master's only clue. */
        pneumatic_log(c, fmi2Fatal, "logStatusFatal", problem);
        free(c->name);
        free(c);
        return NULL;
    }
    gil = py.PyGILState_Ensure();
    problem = import_dispatch(why, sizeof why);
    if (problem == NULL) {
        result = py.PyObject_CallFunction(
            dispatch, "ls(ssssLLLd)", 0L, "instantiate", instanceName != NULL ? instanceName : "",
            fmuGUID != NULL ? fmuGUID : "", fmuResourceLocation != NULL ? fmuResourceLocation : "",
            fmuType == fmi2CoSimulation ? "cs" : "me", ADDRESS(c), ADDRESS(&pneumatic_log),
            (long long)(visible ? 1 : 0) << 1 | (loggingOn ? 1 : 0), 0.0);
        if (result != NULL) {
            c->handle = py.PyLong_AsLong(result);
            py.Py_DecRef(result);
        }
        if (py.PyErr_Occurred() != NULL) {
            take_python_error(why, sizeof why);
            problem = why;
            c->handle = 0;
        }
    }
    py.PyGILState_Release(gil);
    if (problem != NULL) pneumatic_log(c, fmi2Fatal, "logStatusFatal", problem);
    if (c->handle <= 0) {    /* refused: the reason logged by binding, or just above */
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component component) {
    Component *c = component;
    if (c == NULL) return;
    call(c, "free_instance", 0, 0, 0, 0.0, 0.0);
    free(c->name);
    free(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                      size_t nCategories, const fmi2String categories[]) {
    return call(c, "set_debug_logging", (long long)loggingOn, (long long)nCategories,
                ADDRESS(categories), 0.0, 0.0);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return call(c, "setup_experiment", 0, 0, 0, startTime, 0.0);
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return call(c, "enter_initialization_mode", 0, 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return call(c, "exit_initialization_mode", 0, 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    return call(c, "terminate", 0, 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2Reset(fmi2Component c) { return call(c, "reset", 0, 0, 0, 0.0, 0.0); }

/* -- Values: the arrays as addresses, read and written by binding ---------------------- */
#define GETTER_SETTER(Type, type, name)                                                     \
    EXPORT fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[],       \
                                    size_t nvr, type value[]) {                            \
        return call(c, "get_" name, ADDRESS(vr), (long long)nvr, ADDRESS(value), 0.0, 0.0); \
    }                                                                                      \
    EXPORT fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[],       \
                                    size_t nvr, const type value[]) {                      \
        return call(c, "set_" name, ADDRESS(vr), (long long)nvr, ADDRESS(value), 0.0, 0.0); \
    }
GETTER_SETTER(Real, fmi2Real, "real")
GETTER_SETTER(Integer, fmi2Integer, "integer")
GETTER_SETTER(Boolean, fmi2Boolean, "boolean")
GETTER_SETTER(String, fmi2String, "string")

/* -- The FMU's state: a number that binding keeps the state under ----------------------- */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return call(c, "get_fmu_state", ADDRESS(state), 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    return call(c, "set_fmu_state", ADDRESS(state), 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return call(c, "free_fmu_state", ADDRESS(state), 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state,
                                             size_t *size) {
    return call(c, "serialized_fmu_state_size", ADDRESS(state), ADDRESS(size), 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state,
                                        fmi2Byte serializedState[], size_t size) {
    return call(c, "serialize_fmu_state", ADDRESS(state), ADDRESS(serializedState),
                (long long)size, 0.0, 0.0);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                          size_t size, fmi2FMUstate *state) {
    return call(c, "deserialize_fmu_state", ADDRESS(serializedState), (long long)size,
                ADDRESS(state), 0.0, 0.0);
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                               const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown,
                                               const fmi2ValueReference vKnown_ref[],
                                               size_t nKnown, const fmi2Real dvKnown[],
                                               fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    return call(c, "fmi2GetDirectionalDerivative", 0, 0, 0, 0.0, 0.0);
}

/* -- Co-simulation ---------------------------------------------------------------------- */
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t nvr, const fmi2Integer order[],
                                              const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return call(c, "fmi2SetRealInputDerivatives", 0, 0, 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return call(c, "fmi2GetRealOutputDerivatives", 0, 0, 0, 0.0, 0.0);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return call(c, "do_step", 0, 0, 0, currentCommunicationPoint, communicationStepSize);
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    return call(c, "fmi2CancelStep", 0, 0, 0, 0.0, 0.0);
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    return call(c, "get_status", (long long)s, ADDRESS(value), 0, 0.0, 0.0);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    return call(c, "get_status", (long long)s, ADDRESS(value), 1, 0.0, 0.0);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Integer *value) {
    return call(c, "get_status", (long long)s, ADDRESS(value), 2, 0.0, 0.0);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Boolean *value) {
    return call(c, "get_status", (long long)s, ADDRESS(value), 3, 0.0, 0.0);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                      fmi2String *value) {
    return call(c, "get_status", (long long)s, ADDRESS(value), 4, 0.0, 0.0);
}
