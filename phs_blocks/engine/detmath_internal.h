/* What musl's internal libm.h gives its math sources, reduced to what detmath_*.c use. */
#ifndef PHS_DETMATH_INTERNAL_H
#define PHS_DETMATH_INTERNAL_H

#include <float.h>
#include <math.h>
#include <stdint.h>

#define DETMATH_FMA 0
#define WANT_ROUNDING 1
#define TOINT_INTRINSICS 0
#define issignaling_inline(x) 0

#ifdef __GNUC__
#define predict_true(x) __builtin_expect(!!(x), 1)
#define predict_false(x) __builtin_expect(x, 0)
#else
#define predict_true(x) (x)
#define predict_false(x) (x)
#endif

static inline double eval_as_double(double x)
{
	double y = x;
	return y;
}

static inline double fp_barrier(double x)
{
	volatile double y = x;
	return y;
}

static inline void fp_force_eval(double x)
{
	volatile double y;
	y = x;
	(void)y;
}

#define FORCE_EVAL(x) fp_force_eval(x)

#define asuint64(f) ((union {double _f; uint64_t _i;}){f})._i
#define asdouble(i) ((union {uint64_t _i; double _f;}){i})._f

#define EXTRACT_WORDS(hi, lo, d)            \
	do {                                \
		uint64_t __u = asuint64(d); \
		(hi) = __u >> 32;           \
		(lo) = (uint32_t)__u;       \
	} while (0)

#define GET_HIGH_WORD(hi, d)              \
	do {                              \
		(hi) = asuint64(d) >> 32; \
	} while (0)

#define GET_LOW_WORD(lo, d)                   \
	do {                                  \
		(lo) = (uint32_t)asuint64(d); \
	} while (0)

#define INSERT_WORDS(d, hi, lo)                                          \
	do {                                                             \
		(d) = asdouble(((uint64_t)(hi) << 32) | (uint32_t)(lo)); \
	} while (0)

#define SET_HIGH_WORD(d, hi) INSERT_WORDS(d, hi, (uint32_t)asuint64(d))
#define SET_LOW_WORD(d, lo) INSERT_WORDS(d, asuint64(d) >> 32, lo)

static inline double detmath_xflow(uint32_t sign, double y)
{
	return eval_as_double(fp_barrier(sign ? -y : y) * y);
}

static inline double detmath_uflow(uint32_t sign)
{
	return detmath_xflow(sign, 0x1p-767);
}

static inline double detmath_oflow(uint32_t sign)
{
	return detmath_xflow(sign, 0x1p769);
}

static inline double detmath_invalid(double x)
{
	return (x - x) / (x - x);
}

static inline double detmath_divzero(uint32_t sign)
{
	return fp_barrier(sign ? -1.0 : 1.0) / 0.0;
}

#endif
