/* phs_engine: the simulation engine of phs_blocks in plain C99.
 *
 * An assembled port-Hamiltonian system is a *model* (the frozen evaluation plan: constant sparse
 * matrices, the state layout, one group per nonlinear block class and the Jacobian program),
 * loaded from a model file (phs_model_load; written by phs_blocks.engine.model_file). The model
 * is immutable once loaded and may be shared by threads; everything that changes during a run
 * lives in objects that each own their memory: an evaluation workspace (phs_eval), an integrator
 * (Radau IIA or the discrete-gradient method, phs_integrator), a piecewise run (phs_run) and a
 * co-simulation stepper (phs_stepper).
 *
 * The descriptor form integrated here is
 *
 *     E xt' = f(xt, u) = (J - R) e + P s,    s = C y_p + B u,    y_p = P^T e,
 *
 * plus the two quadratures of the energy audit, E_supplied' = y . u and E_dissipated' = e . R e.
 *
 * Conventions: no globals; every function that can fail returns a phs_status, which the caller
 * checks; arrays are row-major; indices are 0-based.
 */
#ifndef PHS_ENGINE_H
#define PHS_ENGINE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A standalone FMU compiles the engine with PHS_API defined empty: only its fmi* functions are
 * exported. */
#ifndef PHS_API
#if defined(_WIN32)
#define PHS_API __declspec(dllexport)
#elif defined(__GNUC__)
#define PHS_API __attribute__((visibility("default")))
#else
#define PHS_API
#endif
#endif

#define PHS_ENGINE_VERSION 1

typedef enum {
    PHS_OK = 0,
    PHS_FAILED = 1,       /* an evaluation outside the model's domain, or not finite */
    PHS_UNDERFLOW = 2,    /* step size underflow */
    PHS_NONFINITE = 3,    /* a non-finite step size, bound or state */
    PHS_NOMEM = 4,        /* out of memory */
    PHS_BADARG = 5,       /* an argument out of range (the message says which) */
    PHS_BADDATA = 6,      /* a model file that is malformed or inconsistent */
    PHS_CALLBACK = 7,     /* a callback (a Python block, signal or progress) asked to stop */
    PHS_MAXSTEPS = 8,     /* the run took more steps than allowed */
    PHS_SINGULAR = 9      /* a singular matrix where one must be regular */
} phs_status;

/* Text of a status code (static storage). */
PHS_API const char* phs_status_text(int status);
PHS_API int phs_engine_version(void);

/* -- block kernels ------------------------------------------------------------------------
 * Batched over nb blocks of one class with npar parameter columns par (nb, npar) and local
 * variables w (nb, nl). Outputs are fully written (zeros included); a non-zero return means the
 * state is outside the model's domain (the integrator then rejects that trial state).
 *   energy: h (nb), grad (nb, nl), hess (nb, nl, nl) or NULL
 *   ports:  g (nb, nslots, n_own), dg (nb, nslots, n_own, nl) or NULL
 *   dissipation: R (nb, na, na), dR (nb, na, na, nl) or NULL                               */
typedef int (*phs_energy_fn)(void* ctx, int nb, int npar, const double* par, int nl, const double* w,
                             double* h, double* grad, double* hess);
typedef int (*phs_ports_fn)(void* ctx, int nb, int npar, const double* par, int nl, int n_own,
                            const double* w, double* g, double* dg);
typedef int (*phs_dissipation_fn)(void* ctx, int nb, int npar, const double* par, int na, int nl,
                                  const double* w, double* R, double* dR);

enum { PHS_ENERGY = 0, PHS_PORTS = 1, PHS_DISSIPATION = 2 };

/* The builtin kernel called `name` ("chamber_energy", ...): its id (> 0) and kind, or 0. */
PHS_API int phs_kernel_id(const char* name, int* kind);
/* Call a builtin kernel directly (tests compare it with the blocks' formulas). */
PHS_API int phs_kernel_energy(int id, int nb, int npar, const double* par, int nl, const double* w,
                              double* h, double* grad, double* hess);
PHS_API int phs_kernel_ports(int id, int nb, int npar, const double* par, int nl, int n_own,
                             const double* w, double* g, double* dg);
PHS_API int phs_kernel_dissipation(int id, int nb, int npar, const double* par, int na, int nl,
                                   const double* w, double* R, double* dR);

/* -- the model file, as named arrays (also what a standalone FMU reads its data from) --------- */
typedef struct phs_file phs_file;
PHS_API int phs_file_open(const void* data, size_t size, phs_file** out, char* err, size_t err_size);
PHS_API void phs_file_free(phs_file* file);
/* Elements of the entry `name` (-1: none) and its type (1 float64, 2 int64). */
PHS_API int64_t phs_file_count(const phs_file* file, const char* name, int* type);
/* The entry's count elements (as doubles; integers converted) / as integers. */
PHS_API int phs_file_reals(const phs_file* file, const char* name, double* out, int64_t count);
PHS_API int phs_file_ints(const phs_file* file, const char* name, int64_t* out, int64_t count);

/* -- the model ---------------------------------------------------------------------------- */
typedef struct phs_model phs_model;

/* Load a model file held in memory (copied: the buffer may be freed afterwards). On failure a
 * message naming what is wrong is written to err (err_size bytes, may be 0). */
PHS_API int phs_model_load(const void* data, size_t size, phs_model** out, char* err, size_t err_size);
PHS_API void phs_model_free(phs_model* model);
/* Sizes: n (states), m (inputs), n_ports, n_kinetic, nnz of df (the Jacobian's pattern). */
PHS_API int phs_model_sizes(const phs_model* model, int64_t out[8]);
/* A group whose kernel is external (id 0 in the model file) gets its function here; every
 * external group must have one before the model is evaluated. */
PHS_API int phs_model_set_energy_kernel(phs_model* model, int group, phs_energy_fn fn, void* ctx);
PHS_API int phs_model_set_ports_kernel(phs_model* model, int group, phs_ports_fn fn, void* ctx);
PHS_API int phs_model_set_dissipation_kernel(phs_model* model, int group, phs_dissipation_fn fn, void* ctx);
/* How many groups of each kind (PHS_ENERGY, PHS_PORTS, PHS_DISSIPATION) and the kernel id of one. */
PHS_API int phs_model_groups(const phs_model* model, int kind);
PHS_API int phs_model_group_kernel(const phs_model* model, int kind, int group);
/* Band layout of the Newton matrices in the model's ordering: kl, ku. */
PHS_API int phs_model_band(const phs_model* model, int* kl, int* ku);
/* The Jacobian's pattern (rows, cols of df, n_df entries each). */
PHS_API int phs_model_df_pattern(const phs_model* model, int64_t* rows, int64_t* cols);

/* -- a model's values from its blocks' parameters (values.c, blocks_linear.c, tolerances.c) ----
 * A *parametric* model file (written by phs_blocks.core.values) carries, besides the plan, every
 * block's class and numeric parameters, the geometry its structure fixes, and the programs that
 * assemble the plan's values from them: stiffness, mass, damping, J - R, the descriptor matrix,
 * the rest state, the kernels' parameter rows and the Jacobian program's constant parts. Its
 * *parameters* are named (beam.E, chamber3.hydraulics.K_f, and the scenario's E, K_f, K_f_3,
 * spring.k, ...): set some, then rebuild, and the model's values are those Python assembles
 * from the same values, number for number. A parameter that would change the structure (nodes,
 * L_e, L_v, a value that is 0 in the build where 0 removes an entry) is fixed and refused.
 *
 * A model is immutable while evaluators, integrators or variants use it: set parameters and
 * rebuild before creating them, or make a *variant* (a new model sharing the base's structure,
 * with values of its own; threads may make and run variants of one base concurrently; the base
 * must outlive its variants). A parameter counts as set when its value differs from its start;
 * where several set parameters reach one block parameter, the higher priority wins (a block's
 * own name, then a per-chamber name, then a shared one). */
enum { PHS_PARAM_FIXED = 1, PHS_PARAM_POSITIVE = 2, PHS_PARAM_NONNEGATIVE = 4, PHS_PARAM_BLOCK = 8 };

/* Named parameters of a model (0: not parametric); the index of `name` (-1: none). */
PHS_API int phs_model_parameter_count(const phs_model* model);
PHS_API int phs_model_parameter_index(const phs_model* model, const char* name);
/* Parameter i: name, value, start (its value in the build), flags (PHS_PARAM_*) and, for a fixed
 * one, why (static storage of the model; any pointer may be NULL). */
PHS_API int phs_model_parameter(const phs_model* model, int i, const char** name, double* value, double* start,
                                int* flags, const char** why);
/* Set parameter i (applied by phs_model_rebuild); a fixed one is refused unless value is its start. */
PHS_API int phs_model_set_parameter(phs_model* model, int i, double value, char* err, size_t err_size);
/* Recompute every value of the model from its parameters (the blocks check theirs). */
PHS_API int phs_model_rebuild(phs_model* model, char* err, size_t err_size);
/* A new model with the structure of `model` and its parameters, then count of them set
 * (index[k] to values[k]), rebuilt. */
PHS_API int phs_model_variant(const phs_model* model, int count, const int* index, const double* values,
                              phs_model** out, char* err, size_t err_size);
/* The model's array `name` as the model file names it ("K.data", "R.data", "JR.data",
 * "mass.data", "x_rest", "de_const", "df_const", "jrh_coef", "E_vals", "energy.0.par", ...):
 * writes at most cap values, returns how many it has (-1: none). */
PHS_API int64_t phs_model_values(const phs_model* model, const char* name, double* out, int64_t cap);
/* The natural scale of every descriptor state (the blocks' natural_scales and the rate rule
 * sqrt(K_qq / M_pp)) for the inputs' magnitudes (m); a parametric model only. */
PHS_API int phs_model_scales(const phs_model* model, const double* magnitudes, double* scales, char* err,
                             size_t err_size);
/* The energy the inputs put in (phs_blocks.simulate.tolerances.input_energy) from the states'
 * scales (n): any model. 0 when it cannot be formed. */
PHS_API int phs_model_input_energy(const phs_model* model, const double* magnitudes, const double* scales,
                                   double* energy);
/* The absolute tolerances (n + 2) of a run: atol_factor rtol [scales, E, E]. */
PHS_API int phs_model_tolerances(const phs_model* model, const double* magnitudes, double rtol, double atol_factor,
                                 double* atol, char* err, size_t err_size);
/* One shipped block class's values (the order of blocks_linear.c) and natural scales, for tests. */
PHS_API int phs_block_class(const char* name);
PHS_API int phs_block_values(int cls, int npar, const double* par, int ngeom, const double* geom, int nout,
                             double* out, char* err, size_t err_size);
PHS_API int phs_block_scales(int cls, int npar, const double* par, int ngeom, const double* geom, int nmag,
                             const double* magnitudes, int nstates, double* scales, char* err, size_t err_size);

/* -- evaluation at a state ----------------------------------------------------------------- */
typedef struct phs_eval phs_eval;

PHS_API int phs_eval_new(const phs_model* model, phs_eval** out);
PHS_API void phs_eval_free(phs_eval* ev);
/* Everything at one descriptor state x (n) with inputs u (m): f (n), H, y . u, e . R e; with
 * jac also the Jacobian program (read with phs_eval_jacobian). */
PHS_API int phs_eval_point(phs_eval* ev, const double* x, const double* u, double* f, double* H,
                           double* p_supplied, double* p_dissipated, int jac);
/* After phs_eval_point: the efforts e (n), the port outputs y_p (n_ports), R e (n), the port
 * matrix' values (on the model's pattern of P). Any pointer may be NULL. */
PHS_API int phs_eval_results(const phs_eval* ev, double* e, double* y_ports, double* Re, double* p_values);
/* After phs_eval_point(..., jac=1): df values (on the df pattern), d(y.u)/dx (n), d(e.R e)/dx (n). */
PHS_API int phs_eval_jacobian(const phs_eval* ev, double* df, double* dp_supplied, double* dp_dissipated);
/* Efforts, energies and port outputs of k states X (k, n): e (k, n), H (k), y_p (k, n_ports). */
PHS_API int phs_observe(phs_eval* ev, int k, const double* X, double* e, double* H, double* y_ports);
/* The state-dependent dissipation matrices at x: R values of every dissipation group, in group
 * order, each (nb, na, na) (total phs_eval_dissipation_size doubles). */
PHS_API int phs_eval_dissipation(phs_eval* ev, const double* x, double* R_values);
PHS_API int phs_eval_dissipation_size(const phs_eval* ev);
/* The midpoint discrete gradient of a step x0 -> x1 (n), in the metric weight (n; NULL: ones). */
PHS_API int phs_eval_discrete_gradient(phs_eval* ev, const double* x0, const double* x1, const double* weight,
                                       double* e_dg);
/* The discrete-gradient right-hand side of a step x0 -> x1 with inputs u: f (n), y.u, e_dg.R e_dg. */
PHS_API int phs_eval_dg_rhs(phs_eval* ev, const double* x0, const double* x1, const double* weight,
                            const double* u, double* f, double* p_supplied, double* p_dissipated);

/* -- input signals (the scenario format's kinds) ------------------------------------------
 * kind and parameters p[0..5]:
 *   CONSTANT value | STEP amplitude, t_on, initial | PULSE amplitude, t_on, t_off |
 *   RAMP slope, t_on, t_off | SINE amplitude, frequency, offset, phase |
 *   SQUARE amplitude, period, duty, offset | TABLE (times, values, n_points) |
 *   CALLBACK fn(ctx, t, left) with its breakpoints given as the table's times.           */
enum { PHS_SIG_CONSTANT = 0, PHS_SIG_STEP = 1, PHS_SIG_PULSE = 2, PHS_SIG_RAMP = 3, PHS_SIG_SINE = 4,
       PHS_SIG_SQUARE = 5, PHS_SIG_TABLE = 6, PHS_SIG_CALLBACK = 7 };

typedef double (*phs_signal_fn)(void* ctx, double t, int left, int* error);

typedef struct {
    int kind;
    double p[6];
    int n_points;          /* TABLE: points; CALLBACK: breakpoints */
    const double* times;   /* TABLE / CALLBACK: n_points, strictly increasing */
    const double* values;  /* TABLE: n_points */
    phs_signal_fn fn;      /* CALLBACK */
    void* ctx;
} phs_signal;

PHS_API int phs_signal_check(const phs_signal* s);
/* The value at t (its left limit with left != 0). */
PHS_API double phs_signal_at(const phs_signal* s, double t, int left);
/* The values at n times (right-continuous). */
PHS_API int phs_signal_sample(const phs_signal* s, int64_t n, const double* times, double* out);
/* Breakpoints in (0, t_end), ascending: writes at most cap of them, returns how many there are
 * (or -1 when t_end is not finite). */
PHS_API int64_t phs_signal_breakpoints(const phs_signal* s, double t_end, double* out, int64_t cap);
/* (c0, c1, t0, amp, omega, phase) of the signal on (a, b]: u = c0 + c1 (t - t0) + amp sin(omega t + phase).
 * Returns PHS_BADARG for a CALLBACK signal (it has no such form). */
PHS_API int phs_signal_piece(const phs_signal* s, double a, double b, double piece[6]);

/* -- integrators ------------------------------------------------------------------------- */
enum { PHS_RADAU = 0, PHS_DISCRETE_GRADIENT = 1 };

typedef struct {
    int method;         /* PHS_RADAU or PHS_DISCRETE_GRADIENT */
    int stages;         /* Radau IIA: 3, 5 or 7 */
    double rtol;
    double max_step;    /* inf: none */
    int64_t max_steps;  /* <= 0: none */
} phs_settings;

/* A problem E y' = fun(t, Y) for the integrators alone (tests on problems with known answers):
 * y = [x (n); q (nq)], the Jacobian of the x rows on a fixed pattern, nothing depends on q. */
typedef int (*phs_fun_fn)(void* ctx, int k, const double* t, const double* Y, double* F);
typedef int (*phs_jac_fn)(void* ctx, double t, const double* y, double* jac_values, double* jq);

typedef struct phs_integrator phs_integrator;

/* Radau IIA on the model's plan with inputs given as pieces (m, 6) (or NULL: zero), atol (n + 2),
 * y0 (n + 2: the descriptor state, then E_supplied, E_dissipated). first_step: NaN to choose. */
PHS_API int phs_integrator_new(const phs_model* model, const phs_settings* settings, const double* atol,
                               double t0, const double* y0, const double* pieces, double first_step,
                               phs_integrator** out);
/* Radau IIA on a problem given by callbacks (dense when jac_rows is NULL), mass (n, n) dense. */
PHS_API int phs_integrator_new_problem(int n, int nq, phs_fun_fn fun, phs_jac_fn jac, void* ctx,
                                       int nnz_jac, const int64_t* jac_rows, const int64_t* jac_cols,
                                       const double* mass, const phs_settings* settings, const double* atol,
                                       double t0, const double* y0, double first_step, phs_integrator** out);
PHS_API void phs_integrator_free(phs_integrator* it);
PHS_API int phs_integrator_size(const phs_integrator* it);  /* N */
PHS_API double phs_integrator_t(const phs_integrator* it);
PHS_API int phs_integrator_y(const phs_integrator* it, double* y);
PHS_API double phs_integrator_h(const phs_integrator* it);
/* One accepted step ending at t_bound at the latest. */
PHS_API int phs_integrator_step(phs_integrator* it, double t_bound);
/* Step until t >= t_stop (steps end at t_bound at the latest), writing the states at times[*k..]
 * passed on the way into the rows of out (nt, N); *k is advanced. progress (may be NULL) is
 * called after every step; a non-zero return stops the run with PHS_CALLBACK. */
typedef int (*phs_progress_fn)(void* ctx, double t);
PHS_API int phs_integrator_run(phs_integrator* it, double t_stop, double t_bound, int64_t nt, const double* times,
                               double* out, int64_t* k, double tol, phs_progress_fn progress, void* ctx);
/* The state at t inside the last step (dense output). */
PHS_API int phs_integrator_dense(const phs_integrator* it, double t, double* out);
/* Entry i (0 <= i < N) of the dense output at t: phs_integrator_dense's value of it. */
PHS_API double phs_integrator_dense_entry(const phs_integrator* it, double t, int i);
/* New inputs (pieces (m, 6)) from now on; call phs_integrator_restart next. */
PHS_API int phs_integrator_set_pieces(phs_integrator* it, const double* pieces);
/* Continue from (t, y) inside the last step after the inputs changed. */
PHS_API int phs_integrator_restart(phs_integrator* it, double t, const double* y);
/* The integrator's whole memory as bytes: size, then a copy; set_state continues from a copy
 * (of an integrator of the same model and settings) bit for bit. */
PHS_API int64_t phs_integrator_state_size(const phs_integrator* it);
PHS_API int phs_integrator_get_state(const phs_integrator* it, void* buffer, int64_t size);
PHS_API int phs_integrator_set_state(phs_integrator* it, const void* buffer, int64_t size);
/* One wording of an integrator's failure with status at time t (method PHS_RADAU or
 * PHS_DISCRETE_GRADIENT), written to err. */
PHS_API void phs_failure_message(int method, int status, double t, char* err, size_t err_size);
/* steps, rejected, f_evals, jacobians, factorisations */
PHS_API int phs_integrator_stats(const phs_integrator* it, int64_t out[5]);
/* The last accepted step's start: t_old and y_old (N); PHS_BADARG before the first step. */
PHS_API int phs_integrator_last_step(const phs_integrator* it, double* t_old, double* y_old);
/* The s-stage Radau IIA constants (s = 3, 5, 7): c (s), gamma, mu_re, mu_im ((s-1)/2), T, TI,
 * dense, A (s, s), err (s). */
PHS_API int phs_radau_tableau(int s, double* c, double* gamma, double* mu_re, double* mu_im, double* T, double* TI,
                              double* err, double* dense, double* A);
/* The evaluation workspace the integrator uses (NULL for a callback problem). */
PHS_API phs_eval* phs_integrator_eval(phs_integrator* it);

/* -- a whole run: piecewise integration across the inputs' breakpoints ---------------------- */
typedef struct {
    int64_t steps, rejected, f_evals, jacobians, factorisations, segments;
} phs_run_stats;

/* Integrate from y0 (n + 2) over [0, t_end] with the inputs signals (m), writing the augmented
 * states at the output times (nt, ascending, within [0, t_end]; times[0] = 0 gets y0) into
 * out (nt, n + 2). Each segment between breakpoints (merged when closer than time_tol) starts
 * a fresh integrator, as a restart at a jump must. */
PHS_API int phs_run(const phs_model* model, const phs_settings* settings, const double* atol,
                    const phs_signal* signals, double t_end, double time_tol, const double* y0,
                    int64_t nt, const double* times, double* out, phs_run_stats* stats,
                    phs_progress_fn progress, void* ctx, char* err, size_t err_size);
/* The segments of a run: breakpoints of all signals in (0, t_end) merged (time_tol), with 0 and
 * t_end: writes at most cap points, returns how many there are. */
PHS_API int64_t phs_segments(const phs_signal* signals, int m, double t_end, double time_tol, double* out,
                             int64_t cap);

/* -- communication steps (co-simulation) --------------------------------------------------- */
typedef struct phs_stepper phs_stepper;

PHS_API int phs_stepper_new(const phs_model* model, const phs_settings* settings, const double* atol,
                            double t0, const double* y0, phs_stepper** out);
PHS_API void phs_stepper_free(phs_stepper* st);
/* Inputs (m) held from now until changed. */
PHS_API int phs_stepper_set_inputs(phs_stepper* st, const double* u);
/* Integrate from the current time to t_new with the inputs held. */
PHS_API int phs_stepper_advance(phs_stepper* st, double t_new);
PHS_API double phs_stepper_t(const phs_stepper* st);
PHS_API int phs_stepper_y(const phs_stepper* st, double* y);
/* Entry i (0 <= i < N) of the state at the present time (phs_stepper_y's y[i]): the dense output
 * of one component when the integrator ran past the present time, the others not formed. */
PHS_API double phs_stepper_y_entry(const phs_stepper* st, int i);
/* The inputs now: held ones as set, followed ones their signal's value (at the segment's start
 * when the present time snapped to it). */
PHS_API int phs_stepper_inputs(const phs_stepper* st, double* u);
/* Efforts, energy and port outputs at the current state. */
PHS_API int phs_stepper_observe(phs_stepper* st, double* e, double* H, double* y_ports);
PHS_API int64_t phs_stepper_state_size(const phs_stepper* st);
PHS_API int phs_stepper_get_state(const phs_stepper* st, void* buffer, int64_t size);
PHS_API int phs_stepper_set_state(phs_stepper* st, const void* buffer, int64_t size);
PHS_API int phs_stepper_stats(const phs_stepper* st, int64_t out[5]);
PHS_API phs_eval* phs_stepper_eval(phs_stepper* st);
/* Inputs that follow signals (a co-simulation with the scenario's own inputs until the master
 * sets them). set_signals copies signals (m; those of inputs that never follow may be CONSTANT
 * 0). follow (m flags) says which inputs follow their signal from now on: their breakpoints in
 * (0, horizon), merged within time_tol * horizon as phs_run merges them, and horizon itself end
 * the integrator's steps and start a fresh integrator, as phs_run does; the other inputs are held
 * (phs_stepper_set_inputs; a change restarts). A breakpoint within snap * max(1, |b|) of a
 * communication point belongs to the step that starts there. Past horizon the breakpoints are
 * listed anew over twice the span. A change of hands starts a fresh integrator. */
PHS_API int phs_stepper_set_signals(phs_stepper* st, const phs_signal* signals);
PHS_API int phs_stepper_follow(phs_stepper* st, const int* follow, double horizon, double time_tol, double snap);

#ifdef __cplusplus
}
#endif
#endif
