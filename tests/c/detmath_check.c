/* The engine's deterministic math against the C library's: prints one hash of the results per
 * function (the same on every platform and compiler if the math is deterministic), the number of
 * results that differ from libm's and the largest difference in units of the last place. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "detmath.h"

static double uniform(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

static uint64_t bits(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static double ulps(double a, double b)
{
    if (a == b || (isnan(a) && isnan(b))) {
        return 0.0;
    }
    double b_abs = fabs(b);
    return fabs(a - b) / (nextafter(b_abs, INFINITY) - b_abs);
}

int main(void)
{
    static const char *names[5] = {"sin", "cos", "atan2", "pow", "log"};
    uint64_t seed = 88172645463325252ULL, hash[5] = {0};
    long differ[5] = {0};
    double worst[5] = {0};
    for (int i = 0; i < 1000000; i++) {
        double x = (uniform(&seed) - 0.5) * 20.0, y = (uniform(&seed) - 0.5) * 20.0;
        double p = (uniform(&seed) - 0.5) * 6.0;
        if (i % 97 == 0) {
            x *= 1e12; /* the large-argument reduction */
        }
        double mine[5] = {phs_sin(x), phs_cos(x), phs_atan2(y, x), phs_pow(fabs(x) + 1e-3, p),
                          phs_log(fabs(x) + 1e-300)};
        double libm[5] = {sin(x), cos(x), atan2(y, x), pow(fabs(x) + 1e-3, p), log(fabs(x) + 1e-300)};
        for (int k = 0; k < 5; k++) {
            hash[k] = hash[k] * 1000003u + bits(mine[k]);
            if (bits(mine[k]) != bits(libm[k])) {
                differ[k]++;
                double u = ulps(mine[k], libm[k]);
                worst[k] = u > worst[k] ? u : worst[k];
            }
        }
    }
    for (int k = 0; k < 5; k++) {
        printf("%s %016llx %ld %.3f\n", names[k], (unsigned long long)hash[k], differ[k], worst[k]);
    }
    /* IEEE special cases, one per line: the function's value printed as its bits */
    double cases[][3] = {{0, 0.0, 0}, {0, -0.0, 0}, {0, INFINITY, 0}, {1, 0.0, 0}, {1, NAN, 0},
                         {2, 0.0, -1.0}, {2, -0.0, -1.0}, {2, 1.0, 0.0}, {2, -1.0, -INFINITY},
                         {3, 0.0, -1.0}, {3, -8.0, 1.0 / 3.0}, {3, 2.0, 1024.0}, {3, 1.0, NAN},
                         {4, 0.0, 0}, {4, -1.0, 0}, {4, 1.0, 0}, {4, INFINITY, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int f = (int)cases[c][0];
        double a = cases[c][1], b = cases[c][2];
        double v = f == 0 ? phs_sin(a) : f == 1 ? phs_cos(a) : f == 2 ? phs_atan2(a, b) : f == 3 ? phs_pow(a, b)
                                                                                              : phs_log(a);
        printf("case %s(%g, %g) = %.17g\n", names[f], a, b, v);
    }
    return 0;
}
