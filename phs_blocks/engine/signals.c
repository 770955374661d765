/* The input signals of the scenario format (phs_blocks/simulate/signals.py states their
 * meaning): values with left limits, breakpoints, and on each segment between breakpoints the
 * form c0 + c1 (t - t0) + amp sin(omega t + phase) that the integrators evaluate. */
#include "internal.h"
#include "detmath.h"

#define PHS_PI 3.141592653589793

static int after(double t, double t0, int left) {
    return left ? t > t0 : t >= t0;
}

int phs_signal_check(const phs_signal* s) {
    if (s == NULL || s->kind < PHS_SIG_CONSTANT || s->kind > PHS_SIG_CALLBACK) {
        return PHS_BADARG;
    }
    if (s->kind == PHS_SIG_TABLE || s->kind == PHS_SIG_CALLBACK) {
        if (s->n_points < 0 || (s->n_points > 0 && s->times == NULL)) {
            return PHS_BADARG;
        }
        if (s->kind == PHS_SIG_TABLE && (s->n_points < 1 || s->values == NULL)) {
            return PHS_BADARG;
        }
        if (s->kind == PHS_SIG_CALLBACK && s->fn == NULL) {
            return PHS_BADARG;
        }
        for (int i = 0; i < s->n_points; i++) {
            if (!isfinite(s->times[i]) || (i && !(s->times[i] > s->times[i - 1])) ||
                (s->kind == PHS_SIG_TABLE && !isfinite(s->values[i]))) {
                return PHS_BADARG;
            }
        }
    }
    if (s->kind == PHS_SIG_SQUARE && !(s->p[1] > 0 && isfinite(s->p[1]))) {
        return PHS_BADARG;
    }
    return PHS_OK;
}

/* np.interp, to the bit: binary search, then slope (x - x_j) + y_j */
static double interpolate(const double* xp, const double* fp, int n, double x) {
    if (x <= xp[0] || n == 1) {
        return fp[0];
    }
    if (x >= xp[n - 1]) {
        return fp[n - 1];
    }
    int lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        if (xp[mid] <= x) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if (x == xp[lo]) {
        return fp[lo];
    }
    double slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo]);
    double v = slope * (x - xp[lo]) + fp[lo];
    if (isnan(v)) {
        v = slope * (x - xp[lo + 1]) + fp[lo + 1];
        if (isnan(v) && fp[lo] == fp[lo + 1]) {
            v = fp[lo];
        }
    }
    return v;
}

double phs_signal_at(const phs_signal* s, double t, int left) {
    const double* p = s->p;
    switch (s->kind) {
    case PHS_SIG_CONSTANT:
        return p[0];
    case PHS_SIG_STEP: /* amplitude, t_on, initial */
        return p[2] + (after(t, p[1], left) ? p[0] : 0.0);
    case PHS_SIG_PULSE: /* amplitude, t_on, t_off */
        return after(t, p[1], left) && !after(t, p[2], left) ? p[0] : 0.0;
    case PHS_SIG_RAMP: { /* slope, t_on, t_off */
        double c = t > p[1] ? t : p[1];
        c = c < p[2] ? c : p[2];
        return p[0] * (c - p[1]);
    }
    case PHS_SIG_SINE: /* amplitude, frequency, offset, phase */
        return p[2] + p[0] * phs_sin(2 * PHS_PI * p[1] * t + p[3]);
    case PHS_SIG_SQUARE: { /* amplitude, period, duty, offset */
        if (t < 0 || (left && t <= 0)) {
            return p[3];
        }
        /* the edges k period and k period + duty period, rounded as the breakpoints are */
        double period = p[1], high_for = p[2] * p[1];
        double k = floor(t / period);
        if (t < k * period || (left && t <= k * period)) {
            k -= 1;
        } else if (t >= (k + 1) * period && !(left && t == (k + 1) * period)) {
            k += 1;
        }
        double fall = k * period + high_for;
        int high = left ? t <= fall : t < fall;
        return p[3] + (high ? p[0] : 0.0);
    }
    case PHS_SIG_TABLE:
        return interpolate(s->times, s->values, s->n_points, t);
    case PHS_SIG_CALLBACK: {
        int error = 0;
        double v = s->fn(s->ctx, t, left, &error);
        return error ? NAN : v;
    }
    default:
        return NAN;
    }
}

int phs_signal_sample(const phs_signal* s, int64_t n, const double* times, double* out) {
    if (s == NULL || n < 0 || (n && (times == NULL || out == NULL)) || phs_signal_check(s) != PHS_OK) {
        return PHS_BADARG;
    }
    for (int64_t i = 0; i < n; i++) {
        out[i] = phs_signal_at(s, times[i], 0);
    }
    return PHS_OK;
}

static int compare(const void* a, const void* b) {
    double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

/* Append t when inside (0, t_end). */
static void keep(double t, double t_end, double* out, int64_t cap, int64_t* count) {
    if (t > 0.0 && t < t_end) {
        if (*count < cap) {
            out[*count] = t;
        }
        (*count)++;
    }
}

int64_t phs_signal_breakpoints(const phs_signal* s, double t_end, double* out, int64_t cap) {
    if (!isfinite(t_end)) {
        return -1;
    }
    int64_t count = 0;
    const double* p = s->p;
    switch (s->kind) {
    case PHS_SIG_STEP:
        keep(p[1], t_end, out, cap, &count);
        break;
    case PHS_SIG_PULSE:
    case PHS_SIG_RAMP:
        keep(p[1], t_end, out, cap, &count);
        keep(p[2], t_end, out, cap, &count);
        break;
    case PHS_SIG_SQUARE: {
        double n = ceil(t_end / p[1]) + 1;
        if (!(n < 1e8)) {
            return -1; /* far more edges than any run could take steps */
        }
        for (double k = 0; k < n; k++) {
            keep(k * p[1], t_end, out, cap, &count);
            keep(k * p[1] + p[2] * p[1], t_end, out, cap, &count);
        }
        break;
    }
    case PHS_SIG_TABLE:
    case PHS_SIG_CALLBACK:
        for (int i = 0; i < s->n_points; i++) {
            keep(s->times[i], t_end, out, cap, &count);
        }
        break;
    default:
        break;
    }
    if (count <= cap && count > 1) { /* ascending, each once */
        qsort(out, (size_t)count, sizeof(double), compare);
        int64_t unique = 1;
        for (int64_t i = 1; i < count; i++) {
            if (out[i] != out[unique - 1]) {
                out[unique++] = out[i];
            }
        }
        count = unique;
    }
    return count;
}

int phs_signal_piece(const phs_signal* s, double a, double b, double piece[6]) {
    piece[1] = piece[3] = piece[4] = piece[5] = 0.0;
    piece[2] = a;
    if (s->kind == PHS_SIG_SINE) {
        piece[0] = s->p[2];
        piece[3] = s->p[0];
        piece[4] = 2 * PHS_PI * s->p[1];
        piece[5] = s->p[3];
        return PHS_OK;
    }
    if (s->kind == PHS_SIG_CALLBACK) {
        return PHS_BADARG;
    }
    if (!(isfinite(b) && b > a)) {
        piece[0] = phs_signal_at(s, a, 0);
        return PHS_OK;
    }
    /* two interior points: at the edges rounding decides which side a value belongs to */
    double t1 = a + (b - a) / 3, t2 = a + 2 * (b - a) / 3;
    double v1 = phs_signal_at(s, t1, 0), v2 = phs_signal_at(s, t2, 0);
    double slope = (v2 - v1) / (t2 - t1);
    piece[0] = v1 - slope * (t1 - a);
    piece[1] = slope;
    return PHS_OK;
}

int64_t phs_segments(const phs_signal* signals, int m, double t_end, double time_tol, double* out, int64_t cap) {
    if (!isfinite(t_end) || !(t_end > 0) || m < 0 || out == NULL || cap < 2) {
        return -1;
    }
    int64_t total = 0;
    for (int i = 0; i < m; i++) {
        int64_t c = phs_signal_breakpoints(&signals[i], t_end, NULL, 0);
        if (c < 0) {
            return -1;
        }
        total += c;
    }
    double* all = NULL;
    if (!PHS_ALLOC(all, total + 2)) {
        return -1;
    }
    int64_t at = 0;
    all[at++] = 0.0;
    all[at++] = t_end;
    for (int i = 0; i < m; i++) {
        at += phs_signal_breakpoints(&signals[i], t_end, all + at, total + 2 - at);
    }
    qsort(all, (size_t)at, sizeof(double), compare);
    /* instants closer than time_tol t_end to the last one kept are one instant; the last is t_end */
    int64_t count = 1;
    double last = all[0];
    out[0] = last;
    for (int64_t i = 1; i < at; i++) {
        if (all[i] - last > time_tol * t_end) {
            last = all[i];
            if (count < cap) {
                out[count] = last;
            }
            count++;
        }
    }
    if (count <= cap) {
        out[count - 1] = t_end;
    }
    free(all);
    return count;
}
