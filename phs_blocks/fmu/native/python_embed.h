/* Embedding Python in an FMU binary, shared by fmi2_python.c and fmi3_python.c (phs_blocks).
 *
 * The Python C API is resolved at run time (dlsym): from the process when a Python is loaded
 * (a Python host, or a preloaded libpython), else from a libpython opened here. Python is
 * started once if needed and never finalised. Every FMI call goes to a method of the instance's
 * bridge object (resources/phs_fmi_bridge.py), which answers with a status.
 */
#ifndef PHS_PYTHON_EMBED_H
#define PHS_PYTHON_EMBED_H

#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
#define PTR(p) ((unsigned long long)(uintptr_t)(p))

static void exception_text(char *buf, size_t size);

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
static PyObject *bridge_create = NULL; /* phs_fmi_bridge.create, kept for the library's life */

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
        snprintf(path, sizeof path, "%s/phs_fmi_bridge.py", resources);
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

/* ---- instances --------------------------------------------------------------------------- */
typedef struct Instance {
    PyObject *bridge;
    /* passes one message to the host's logger (FMI 2.0 and 3.0 loggers differ) */
    void (*log)(struct Instance *, int status, const char *category, const char *message);
    void *logger, *env;
    char *name;
    int logging_on;
} Instance;

#define MESSAGES_PENDING 16 /* added to a status by the bridge: messages wait in bridge.drain() */
#define STATUS_ERROR 3

/* Warnings and worse always reach the host; OK messages only with logging on. */
static void emit(Instance *c, int status, const char *category, const char *message) {
    if (c->log && (c->logging_on || status != 0)) c->log(c, status, category, message);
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

/* Log a list of (status, category, message) tuples; the GIL is held. */
static void emit_all(Instance *c, PyObject *list) {
    Py_ssize_t n = list ? py.PyList_Size(list) : 0;
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *item = py.PyList_GetItem(list, k);
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(item, 0));
        const char *category = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 1));
        const char *message = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 2));
        if (category && message) emit(c, (int)status, category, message);
    }
    if (py.PyErr_Occurred()) py.PyErr_Clear();
}

/* Pass the bridge's queued messages to the logger; the GIL is held. */
static void drain(Instance *c) {
    PyObject *method = py.PyObject_GetAttrString(c->bridge, "drain");
    PyObject *list = method ? py.PyObject_CallObject(method, NULL) : NULL;
    if (method) py.Py_DecRef(method);
    if (!list) {
        char text[512];
        exception_text(text, sizeof text);
        emit(c, STATUS_ERROR, "logStatusError", text);
        return;
    }
    emit_all(c, list);
    py.Py_DecRef(list);
}

/* bridge.<method>(*args) with args built from fmt (a tuple format); the bridge returns a status
 * (plus MESSAGES_PENDING when it has logged something). Returns the status (0-5). */
static int call(Instance *c, const char *method, const char *fmt, ...) {
    if (!c || !c->bridge) return STATUS_ERROR;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    va_list args;
    va_start(args, fmt);
    PyObject *tuple = py.Py_VaBuildValue(fmt, args);
    va_end(args);
    PyObject *f = py.PyObject_GetAttrString(c->bridge, method);
    PyObject *result = f && tuple ? py.PyObject_CallObject(f, tuple) : NULL;
    long status = STATUS_ERROR;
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
        emit(c, STATUS_ERROR, "logStatusError", message);
        status = STATUS_ERROR;
    }
    if (status >= MESSAGES_PENDING) {
        status -= MESSAGES_PENDING;
        drain(c);
    }
    py.PyGILState_Release(gil);
    return status < 0 || status > 5 ? STATUS_ERROR : (int)status;
}

/* A new instance with its bridge, or NULL (the reason logged). */
static Instance *new_instance(const char *name, const char *resources, const char *token, int visible,
                              int logging_on, void (*log)(Instance *, int, const char *, const char *),
                              void *logger, void *env) {
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->log = log;
    c->logger = logger;
    c->env = env;
    c->name = strdup(name ? name : "");
    c->logging_on = logging_on != 0;
    char message[1400];
    if (!ensure_python(resources)) {
        snprintf(message, sizeof message, "cannot instantiate: %s", python_problem);
        emit(c, STATUS_ERROR, "logStatusError", message);
        free(c->name);
        free(c);
        return NULL;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *args = build("(sssii)", resources, c->name, token ? token : "", visible != 0, logging_on != 0);
    PyObject *pair = args ? py.PyObject_CallObject(bridge_create, args) : NULL; /* (bridge or None, messages) */
    if (args) py.Py_DecRef(args);
    if (pair) {
        PyObject *bridge = py.PyTuple_GetItem(pair, 0);
        PyObject *ready = bridge ? py.PyObject_GetAttrString(bridge, "drain") : NULL; /* None has no drain */
        if (ready) {
            py.Py_DecRef(ready);
            py.Py_IncRef(bridge);
            c->bridge = bridge;
        }
        if (py.PyErr_Occurred()) py.PyErr_Clear();
        emit_all(c, py.PyTuple_GetItem(pair, 1));
        py.Py_DecRef(pair);
    }
    if (py.PyErr_Occurred()) {
        char text[1024];
        exception_text(text, sizeof text);
        snprintf(message, sizeof message, "cannot instantiate: %s", text);
        emit(c, STATUS_ERROR, "logStatusError", message);
    }
    py.PyGILState_Release(gil);
    if (!c->bridge) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

static void free_instance(Instance *c) {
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

#endif
