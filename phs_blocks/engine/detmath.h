/* Deterministic elementary functions: the same bits on every platform (see detmath_trig.c). */
#ifndef PHS_DETMATH_H
#define PHS_DETMATH_H

double phs_sin(double x);
double phs_cos(double x);
double phs_atan2(double y, double x);
double phs_pow(double x, double y);
double phs_log(double x);

#endif
