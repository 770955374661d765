/* A standalone FMU's instance, shared by the FMI 2.0 and 3.0 wrappers (fmi2.c, fmi3.c): the
 * variables, the outputs, the parameters, the inputs following the scenario's signals, the
 * stepper, the energy audit, the FMU state and the logging. Everything it knows of the model is
 * in resources/phs_model.bin, the engine's model file extended with the FMU's entries (fmu.*,
 * written by phs_blocks/fmu/standalone.py). No Python is loaded, linked or needed.
 *
 * Every function returns an fmu_status and never aborts: a refused call logs why (errors and
 * warnings always, OK messages only with logging on) and answers with its status. */
#ifndef PHS_FMU_MODEL_H
#define PHS_FMU_MODEL_H

#include <stddef.h>
#include <stdint.h>

typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3, FMU_FATAL = 4 } fmu_status;

/* The wrapper's logger: one formatted message (no format directives left in it). */
typedef void (*fmu_log_fn)(void* env, const char* instance, int status, const char* category, const char* message);

typedef struct fmu_model fmu_model;

/* The instance of the model in the folder `resources` (a path, not a URI); token: the GUID /
 * instantiation token the importer read from modelDescription.xml (checked). NULL on failure,
 * after logging why. */
fmu_model* fmu_new(const char* resources, const char* instance, const char* token, int fmi_version,
                   fmu_log_fn log, void* env, int logging_on);
/* Whether `p` is a live instance (its magic number; cleared when freed). */
int fmu_valid(const void* p);
void fmu_free(fmu_model* f);
void fmu_set_logging(fmu_model* f, int on);

int fmu_setup(fmu_model* f, int tolerance_defined, double tolerance, double start, int stop_defined, double stop);
int fmu_enter_initialization(fmu_model* f);
int fmu_exit_initialization(fmu_model* f);
int fmu_terminate(fmu_model* f);
int fmu_reset(fmu_model* f);
int fmu_do_step(fmu_model* f, double t, double h);
double fmu_time(const fmu_model* f);

int fmu_get_real(fmu_model* f, const uint32_t* vr, size_t n, double* values);
int fmu_set_real(fmu_model* f, const uint32_t* vr, size_t n, const double* values);
int fmu_get_boolean(fmu_model* f, const uint32_t* vr, size_t n, int* values);
int fmu_set_boolean(fmu_model* f, const uint32_t* vr, size_t n, const int* values);
/* Value references of other types than Real/Boolean: refused with a message naming the call. */
int fmu_refuse(fmu_model* f, const char* call, const char* why);

/* FMU states: opaque handles owned by the instance (freed with it). get reuses *state when it
 * is one of this instance's; free accepts the handle itself or a pointer to it. */
int fmu_get_state(fmu_model* f, void** state);
int fmu_set_state(fmu_model* f, void* state);
int fmu_free_state(fmu_model* f, void* state_or_pointer);
int fmu_serialized_size(fmu_model* f, void* state, size_t* size);
int fmu_serialize(fmu_model* f, void* state, unsigned char* out, size_t size);
int fmu_deserialize(fmu_model* f, const unsigned char* data, size_t size, void** state);

/* Log one message (status, category) as the instance does. */
void fmu_log(fmu_model* f, int status, const char* format, ...);

#endif
