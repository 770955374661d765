/* FMI 2.0 co-simulation binary that runs a Python slave (phs_blocks' own wrapper).
 *
 * Built by `phs-blocks fmu build` when a C compiler is present; it replaces pythonfmu's binary,
 * whose library finalises the embedded interpreter when it is unloaded (with numpy/scipy
 * imported that crashes the host at exit or at the next instantiation). Here:
 *
 * - the interpreter is never finalised: a Python this library started lives until the process
 *   ends, and a Python that was already running (a Python host) is only borrowed;
 * - no Python object points into this library (no callbacks, no C functions given to Python),
 *   so a host may unload it at any time;
 * - the Python C API is resolved at run time (dlsym), from the process (Python hosts, or a
 *   preloaded libpython) or else from a libpython this library opens itself: the binary needs
 *   no Python headers to build, uses only the stable ABI and needs no LD_PRELOAD;
 * - every call goes to resources/phs_fmi2_bridge.py (stdlib only), which calls the slave
 *   (a pythonfmu Fmi2Slave) and turns every Python exception into a status and a log message:
 *   nothing here is fatal, no instance is freed behind the host's back.
 *
 * Messages with status warning and above always reach the host's logger (an instantiation
 * that fails says why, e.g. which package the host's Python lacks); fmi2OK messages only with
 * logging on.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------------- */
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
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* ---- the Python C API, resolved at run time ---------------------------------------------- */
typedef struct _object PyObject;
typedef ptrdiff_t Py_ssize_t;
typedef int PyGILState_STATE;

static struct {
    int (*Py_IsInitialized)(void);
    void (*Py_InitializeEx)(int);
    void *(*PyEval_SaveThread)(void);
    PyGILState_STATE (*PyGILState_Ensure)(void);
    void (*PyGILState_Release)(PyGILState_STATE);
    PyObject *(*PyImport_ImportModule)(const char *);
    PyObject *(*PyObject_GetAttrString)(PyObject *, const char *);
    PyObject *(*PyObject_CallObject)(PyObject *, PyObject *);
    PyObject *(*Py_VaBuildValue)(const char *, va_list);
    PyObject *(*PyDict_GetItemString)(PyObject *, const char *);
    PyObject *(*PyTuple_GetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*PyList_Size)(PyObject *);
    PyObject *(*PyList_GetItem)(PyObject *, Py_ssize_t);
    long (*PyLong_AsLong)(PyObject *);
    const char *(*PyUnicode_AsUTF8)(PyObject *);
    PyObject *(*PyObject_Str)(PyObject *);
    PyObject *(*PyErr_Occurred)(void);
    void (*PyErr_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*PyErr_Clear)(void);
    void (*Py_IncRef)(PyObject *);
    void (*Py_DecRef)(PyObject *);
} py;

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready = 0;
static char python_problem[1024];
static PyObject *bridge_create = NULL; /* phs_fmi2_bridge.create, kept for the library's life */

static int resolve(void *lib) {
#define SYM(name)                                                                                  \
    if (!(*(void **)&py.name = dlsym(lib, #name))) {                                               \
        snprintf(python_problem, sizeof python_problem, "the Python C API function %s is missing", #name); \
        return 0;                                                                                  \
    }
    SYM(Py_IsInitialized) SYM(Py_InitializeEx) SYM(PyEval_SaveThread) SYM(PyGILState_Ensure)
    SYM(PyGILState_Release) SYM(PyImport_ImportModule) SYM(PyObject_GetAttrString) SYM(PyObject_CallObject)
    SYM(Py_VaBuildValue) SYM(PyDict_GetItemString) SYM(PyTuple_GetItem) SYM(PyList_Size) SYM(PyList_GetItem)
    SYM(PyLong_AsLong) SYM(PyUnicode_AsUTF8) SYM(PyObject_Str) SYM(PyErr_Occurred) SYM(PyErr_Fetch)
    SYM(PyErr_Clear) SYM(Py_IncRef) SYM(Py_DecRef)
#undef SYM
    return 1;
}

/* The Python API from the process, else from a libpython: $PHS_BLOCKS_LIBPYTHON, the one the
 * FMU was built with (resources/libpython.txt: path, then soname), else libpython3.so. */
static int find_python(const char *resources) {
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) return resolve(RTLD_DEFAULT);
    char candidates[4][1024] = {{0}};
    const char *env = getenv("PHS_BLOCKS_LIBPYTHON");
    if (env) snprintf(candidates[0], sizeof candidates[0], "%s", env);
    char file[4096];
    snprintf(file, sizeof file, "%s/libpython.txt", resources);
    FILE *f = fopen(file, "r");
    if (f) {
        for (int k = 1; k < 3 && fgets(candidates[k], sizeof candidates[k], f); k++)
            candidates[k][strcspn(candidates[k], "\r\n")] = 0;
        fclose(f);
    }
    snprintf(candidates[3], sizeof candidates[3], "libpython3.so");
    char tried[900] = "";
    for (int k = 0; k < 4; k++) {
        if (!candidates[k][0]) continue;
        void *lib = dlopen(candidates[k], RTLD_NOW | RTLD_GLOBAL);
        if (lib && dlsym(lib, "Py_IsInitialized")) return resolve(lib);
        size_t used = strlen(tried);
        snprintf(tried + used, sizeof tried - used, "%s%s", used ? ", " : "", candidates[k]);
    }
    snprintf(python_problem, sizeof python_problem,
             "no Python in this process and no libpython found (tried %s): set PHS_BLOCKS_LIBPYTHON to the "
             "shared libpython of a Python that has the packages in resources/requirements.txt", tried);
    return 0;
}

/* ---- instances --------------------------------------------------------------------------- */
typedef struct {
    PyObject *bridge;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int logging_on;
} Instance;

#define MESSAGES_PENDING 16 /* added to a status by the bridge: messages wait in bridge.drain() */

static void emit(const char *name, fmi2CallbackLogger logger, fmi2ComponentEnvironment env, int logging_on,
                 fmi2Status status, const char *category, const char *message) {
    if (logger && (logging_on || status != fmi2OK))
        logger(env, name, status, category, "%s", message);
}

/* The pending Python exception as text (cleared); the GIL is held. */
static void exception_text(char *buf, size_t size) {
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py.PyErr_Fetch(&type, &value, &trace);
    PyObject *text = value ? py.PyObject_Str(value) : NULL;
    const char *s = text ? py.PyUnicode_AsUTF8(text) : NULL;
    snprintf(buf, size, "%s", s ? s : "unknown Python error");
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    if (text) py.Py_DecRef(text);
    if (type) py.Py_DecRef(type);
    if (value) py.Py_DecRef(value);
    if (trace) py.Py_DecRef(trace);
}

/* Pass the bridge's queued messages to the logger; the GIL is held. */
static void drain(PyObject *bridge, const char *name, fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                  int logging_on) {
    PyObject *method = py.PyObject_GetAttrString(bridge, "drain");
    PyObject *list = method ? py.PyObject_CallObject(method, NULL) : NULL;
    if (method) py.Py_DecRef(method);
    if (!list) {
        char text[512];
        exception_text(text, sizeof text);
        emit(name, logger, env, 1, fmi2Error, "logStatusError", text);
        return;
    }
    Py_ssize_t n = py.PyList_Size(list);
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *item = py.PyList_GetItem(list, k); /* (status, category, message) */
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(item, 0));
        const char *category = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 1));
        const char *message = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 2));
        if (category && message) emit(name, logger, env, logging_on, (fmi2Status)status, category, message);
    }
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    py.Py_DecRef(list);
}

/* bridge.<method>(*args) with args built from fmt (a tuple format); the bridge returns a status
 * (plus MESSAGES_PENDING when it has logged something). */
static fmi2Status call(Instance *c, const char *method, const char *fmt, ...) {
    if (!c || !c->bridge) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    va_list args;
    va_start(args, fmt);
    PyObject *tuple = py.Py_VaBuildValue(fmt, args);
    va_end(args);
    PyObject *f = py.PyObject_GetAttrString(c->bridge, method);
    PyObject *result = f && tuple ? py.PyObject_CallObject(f, tuple) : NULL;
    long status = fmi2Error;
    if (result) {
        status = py.PyLong_AsLong(result);
        py.Py_DecRef(result);
    }
    if (f) py.Py_DecRef(f);
    if (tuple) py.Py_DecRef(tuple);
    if (py.PyErr_Occurred()) {
        char text[1024], message[1200];
        exception_text(text, sizeof text);
        snprintf(message, sizeof message, "%s failed in the FMI bridge: %s", method, text);
        emit(c->name, c->logger, c->env, 1, fmi2Error, "logStatusError", message);
        status = fmi2Error;
    }
    if (status >= MESSAGES_PENDING) {
        status -= MESSAGES_PENDING;
        drain(c->bridge, c->name, c->logger, c->env, c->logging_on);
    }
    py.PyGILState_Release(gil);
    return status < fmi2OK || status > fmi2Pending ? fmi2Error : (fmi2Status)status;
}

static PyObject *build(const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    PyObject *result = py.Py_VaBuildValue(fmt, args);
    va_end(args);
    return result;
}

/* "file:///a/b%20c" -> "/a/b c" (a plain path is kept). */
static void uri_to_path(const char *uri, char *out, size_t size) {
    const char *p = uri ? uri : "";
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (*p != '/') p = strchr(p, '/') ? strchr(p, '/') : p; /* file://host/path */
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    size_t n = 0;
    for (; *p && n + 1 < size; p++) {
        unsigned int byte;
        if (*p == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &byte) == 1) {
            out[n++] = (char)byte;
            p += 2;
        } else {
            out[n++] = *p;
        }
    }
    while (n > 1 && out[n - 1] == '/') n--;
    out[n] = 0;
}

/* Start or borrow Python and load the bridge once per library; 0 with python_problem set. */
static int ensure_python(const char *resources) {
    pthread_mutex_lock(&python_lock);
    if (!python_ready && find_python(resources)) {
        if (!py.Py_IsInitialized()) {
            py.Py_InitializeEx(0); /* no signal handlers: they belong to the host */
            py.PyEval_SaveThread(); /* let any thread take the GIL; never finalised */
        }
        python_ready = 1;
    }
    int ok = python_ready;
    if (ok && !bridge_create) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        char path[4200];
        snprintf(path, sizeof path, "%s/phs_fmi2_bridge.py", resources);
        PyObject *runpy = py.PyImport_ImportModule("runpy");
        PyObject *run_path = runpy ? py.PyObject_GetAttrString(runpy, "run_path") : NULL;
        PyObject *namespace = NULL;
        if (run_path) {
            PyObject *args = build("(s)", path);
            namespace = args ? py.PyObject_CallObject(run_path, args) : NULL;
            if (args) py.Py_DecRef(args);
        }
        PyObject *create = namespace ? py.PyDict_GetItemString(namespace, "create") : NULL;
        if (create) {
            py.Py_IncRef(create);
            bridge_create = create;
        } else {
            char text[700];
            if (py.PyErr_Occurred()) exception_text(text, sizeof text);
            else snprintf(text, sizeof text, "no function 'create' in it");
            snprintf(python_problem, sizeof python_problem, "cannot load %s: %s", path, text);
            ok = 0;
        }
        if (namespace) py.Py_DecRef(namespace);
        if (run_path) py.Py_DecRef(run_path);
        if (runpy) py.Py_DecRef(runpy);
        py.PyGILState_Release(gil);
    }
    pthread_mutex_unlock(&python_lock);
    return ok;
}

/* ---- FMI 2.0 functions --------------------------------------------------------------------- */
#define PTR(p) ((unsigned long long)(uintptr_t)(p))

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
    char resources[4096], message[1400];
    if (fmuType != fmi2CoSimulation) {
        emit(name, logger, env, 1, fmi2Error, "logStatusError", "this FMU is for co-simulation only");
        return NULL;
    }
    uri_to_path(fmuResourceLocation, resources, sizeof resources);
    if (!ensure_python(resources)) {
        snprintf(message, sizeof message, "cannot instantiate: %s", python_problem);
        emit(name, logger, env, 1, fmi2Error, "logStatusError", message);
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = logger;
    c->env = env;
    c->name = strdup(name);
    c->logging_on = loggingOn != 0;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *args = build("(sssii)", resources, name, fmuGUID ? fmuGUID : "", visible != 0, loggingOn != 0);
    PyObject *pair = args ? py.PyObject_CallObject(bridge_create, args) : NULL; /* (bridge or None, messages) */
    if (args) py.Py_DecRef(args);
    if (pair) {
        PyObject *bridge = py.PyTuple_GetItem(pair, 0);
        if (bridge) {
            PyObject *ready = py.PyObject_GetAttrString(bridge, "drain"); /* None has no drain */
            if (ready) {
                py.Py_DecRef(ready);
                py.Py_IncRef(bridge);
                c->bridge = bridge;
            } else {
                py.PyErr_Clear();
            }
        }
        PyObject *messages = py.PyTuple_GetItem(pair, 1);
        Py_ssize_t n = messages ? py.PyList_Size(messages) : 0;
        for (Py_ssize_t k = 0; k < n; k++) {
            PyObject *item = py.PyList_GetItem(messages, k);
            long status = py.PyLong_AsLong(py.PyTuple_GetItem(item, 0));
            const char *category = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 1));
            const char *text = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 2));
            if (category && text) emit(name, logger, env, c->logging_on, (fmi2Status)status, category, text);
        }
        py.Py_DecRef(pair);
    }
    if (py.PyErr_Occurred()) {
        char text[1024];
        exception_text(text, sizeof text);
        snprintf(message, sizeof message, "cannot instantiate: %s", text);
        emit(name, logger, env, 1, fmi2Error, "logStatusError", message);
    }
    py.PyGILState_Release(gil);
    if (!c->bridge) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component component) {
    Instance *c = component;
    if (!c) return;
    if (c->bridge) {
        call(c, "free", "()");
        PyGILState_STATE gil = py.PyGILState_Ensure();
        py.Py_DecRef(c->bridge);
        py.PyGILState_Release(gil);
    }
    free(c->name);
    free(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    Instance *c = component;
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    c->logging_on = loggingOn != 0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    return call(c, "setup_experiment", "(ididd)", toleranceDefined != 0, tolerance, stopTimeDefined != 0, startTime,
                stopTime);
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return call(c, "enter_initialization_mode", "()"); }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return call(c, "exit_initialization_mode", "()"); }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { return call(c, "terminate", "()"); }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { return call(c, "reset", "()"); }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return call(c, "get_real", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return call(c, "get_integer", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return call(c, "get_boolean", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return call(c, "get_string", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return call(c, "set_real", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Integer value[]) {
    return call(c, "set_integer", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Boolean value[]) {
    return call(c, "set_boolean", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return call(c, "set_string", "(KnK)", PTR(vr), (Py_ssize_t)nvr, PTR(value));
}

/* An FMU state is a handle (1, 2, ...) into the bridge's table of Python states. */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return call(c, "get_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    return call(c, "set_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return call(c, "free_state", "(K)", PTR(state));
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    return call(c, "serialized_size", "(KK)", PTR(state), PTR(size));
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    return call(c, "serialize", "(KKn)", PTR(state), PTR(bytes), (Py_ssize_t)size);
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    return call(c, "deserialize", "(KnK)", PTR(bytes), (Py_ssize_t)size, PTR(state));
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                               fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return call(c, "unsupported", "(s)", "fmi2GetDirectionalDerivative");
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return call(c, "unsupported", "(s)", "fmi2SetRealInputDerivatives");
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return call(c, "unsupported", "(s)", "fmi2GetRealOutputDerivatives");
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return call(c, "do_step", "(dd)", currentCommunicationPoint, communicationStepSize);
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return call(c, "unsupported", "(s)", "fmi2CancelStep"); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return call(c, "unsupported", "(s)", "fmi2GetStatus");
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    return call(c, "real_status", "(iK)", (int)s, PTR(value));
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return call(c, "unsupported", "(s)", "fmi2GetIntegerStatus");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    return call(c, "boolean_status", "(iK)", (int)s, PTR(value));
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return call(c, "unsupported", "(s)", "fmi2GetStringStatus");
}
