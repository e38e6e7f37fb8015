/* The source-map kernel of posecore.warpers.maps in C with AVX2: the same arithmetic, in the
 * same order, as the numba kernel maps._source_map, so that the two fill bitwise identical maps.
 *
 * The rows of a triangle are computed four at a time, one row per lane of a 4-double vector:
 * every lane performs exactly the scalar kernel's operations on its row (no reassociation, no
 * fused multiply-add: build with -ffp-contract=off), so each stored float is the one the numba
 * kernel stores.  A row's first HEAD pixels are stored without a branch, the stores past the
 * span's end into the spill pixel (the buffer's last), as in maps._span.
 *
 * fill(screen, tris, order, attr, x0, y0, h, w, sx, sy, flat) fills the map; has_avx2() says
 * whether this build and this CPU run the kernel (maps.py falls back to numba when not).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#define HAVE_KERNEL 1
#include <immintrin.h>

#define AVX2 __attribute__((target("avx2")))
/* pixel centres this close to a triangle count as inside it (maps.TOL) */
#define TOL 1e-6
/* pixels of every row stored without a branch (most spans are at most this long) */
#define HEAD 6

typedef __m256d V4;

static inline int64_t index_at(const void *a, int wide, int64_t i)
{
    return wide ? ((const int64_t *)a)[i] : (int64_t)((const int32_t *)a)[i];
}

/* int(math.ceil(x)) and int(math.floor(x)) of the numba kernel: truncate, then step */
static inline int64_t ceil_int(double x) { int64_t t = (int64_t)x; return t + ((double)t < x); }
static inline int64_t floor_int(double x) { int64_t t = (int64_t)x; return t - ((double)t > x); }
static inline int64_t max_int(int64_t a, int64_t b) { return a > b ? a : b; }
static inline int64_t min_int(int64_t a, int64_t b) { return a < b ? a : b; }

/* maps._slope: dx/dy of an edge evaluated from its lower vertex, 0 for a horizontal one */
static inline double slope(double xa, double ya, double xb, double yb)
{
    double dy = yb - ya;
    double q = (xb - xa) / (dy > 0 ? dy : 1.0);
    return yb > ya ? q : 0.0;
}

AVX2 static inline __m128d high(__m128d p) { return _mm_unpackhi_pd(p, p); }

/* The rows of one triangle, four at a time.  The constants are the per-triangle values of
 * maps._source_map broadcast to the four lanes. */
typedef struct {
    V4 qx0, qy0, qx1, qy1, qy2, s02, s01, s12, above1, below1, last;
    V4 uo, ux, uy, vo, vx, vy, step;
} Triangle;

AVX2 static void triangle_rows(const Triangle *t, int64_t r0, int64_t r1, int64_t row, int64_t w,
                               V4 first_col, V4 last_col, double *pix, double *spill)
{
    const V4 lane = _mm256_set_pd(3.5, 2.5, 1.5, 0.5), tol = _mm256_set1_pd(TOL);
    const V4 half = _mm256_set1_pd(0.5), one = _mm256_set1_pd(1.0);
    for (int64_t base = r0; base <= r1; base += 4, row += 4 * w) {
        /* the rows' centres: r + 0.5 exactly, as the scalar kernel's yc */
        V4 yc = _mm256_add_pd(_mm256_set1_pd((double)base), lane);
        V4 ycl = _mm256_min_pd(_mm256_max_pd(yc, t->qy0), t->qy2);
        /* the long edge 0-2 and the short edges 0-1 and 1-2 at the row, each from its lower vertex */
        V4 xa = _mm256_add_pd(t->qx0, _mm256_mul_pd(_mm256_sub_pd(ycl, t->qy0), t->s02));
        V4 xb = _mm256_add_pd(t->qx0, _mm256_mul_pd(_mm256_sub_pd(_mm256_min_pd(ycl, t->qy1), t->qy0), t->s01));
        V4 xc = _mm256_add_pd(t->qx1, _mm256_mul_pd(_mm256_sub_pd(_mm256_max_pd(ycl, t->qy1), t->qy1), t->s12));
        /* below vertex 1 the span lies between edges 0-2 and 0-1, above it between 0-2 and 1-2,
         * at it (within TOL) between all three edges and the vertex */
        V4 below = _mm256_cmp_pd(yc, t->above1, _CMP_LT_OQ), above = _mm256_cmp_pd(yc, t->below1, _CMP_NLE_UQ);
        V4 e1 = _mm256_blendv_pd(xb, xc, above), e2 = _mm256_blendv_pd(xc, xb, below);
        V4 e3 = _mm256_blendv_pd(_mm256_blendv_pd(t->qx1, xc, above), xb, below);
        V4 xl = _mm256_min_pd(_mm256_min_pd(_mm256_min_pd(xa, e1), e2), e3);
        V4 xr = _mm256_max_pd(_mm256_max_pd(_mm256_max_pd(xa, e1), e2), e3);
        /* the span's first and last columns; a nan end gives an empty span, as in numba */
        V4 c0 = _mm256_max_pd(_mm256_round_pd(_mm256_sub_pd(_mm256_sub_pd(xl, tol), half),
                                              _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC), first_col);
        V4 c1 = _mm256_min_pd(last_col, _mm256_round_pd(_mm256_sub_pd(_mm256_add_pd(xr, tol), half),
                                                        _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
        /* pixels in the span; none in the lanes past the triangle's last row */
        V4 in_triangle = _mm256_cmp_pd(yc, t->last, _CMP_LE_OQ);
        V4 count = _mm256_and_pd(in_triangle, _mm256_add_pd(_mm256_sub_pd(c1, c0), one));
        int32_t c0s[4], ns[4];
        _mm_storeu_si128((__m128i *)c0s, _mm256_cvttpd_epi32(c0));
        _mm_storeu_si128((__m128i *)ns, _mm256_cvttpd_epi32(count));
        V4 py = _mm256_sub_pd(yc, half);
        V4 u = _mm256_add_pd(_mm256_add_pd(t->uo, _mm256_mul_pd(t->ux, c0)), _mm256_mul_pd(t->uy, py));
        V4 v = _mm256_add_pd(_mm256_add_pd(t->vo, _mm256_mul_pd(t->vx, c0)), _mm256_mul_pd(t->vy, py));
        double *p[4] = {pix + row + c0s[0], pix + row + w + c0s[1],
                        pix + row + 2 * w + c0s[2], pix + row + 3 * w + c0s[3]};
#pragma GCC unroll 8
        for (int j = 0; j < HEAD; j++) {
            __m128 uf = _mm256_cvtpd_ps(u), vf = _mm256_cvtpd_ps(v);
            __m128 rows01 = _mm_unpacklo_ps(uf, vf), rows23 = _mm_unpackhi_ps(uf, vf);
            _mm_storel_pi((__m64 *)(j < ns[0] ? p[0] + j : spill), rows01);
            _mm_storeh_pi((__m64 *)(j < ns[1] ? p[1] + j : spill), rows01);
            _mm_storel_pi((__m64 *)(j < ns[2] ? p[2] + j : spill), rows23);
            _mm_storeh_pi((__m64 *)(j < ns[3] ? p[3] + j : spill), rows23);
            u = _mm256_add_pd(u, t->ux);
            v = _mm256_add_pd(v, t->vx);
        }
        if (ns[0] > HEAD || ns[1] > HEAD || ns[2] > HEAD || ns[3] > HEAD) {
            double us[4], vs[4];
            _mm256_storeu_pd(us, u);
            _mm256_storeu_pd(vs, v);
            __m128d step = _mm256_castpd256_pd128(t->step);
            for (int r = 0; r < 4; r++) {
                __m128d uv = _mm_set_pd(vs[r], us[r]);
                for (int64_t j = HEAD; j < ns[r]; j++) {
                    _mm_storel_pd(p[r] + j, _mm_castps_pd(_mm_cvtpd_ps(uv)));
                    uv = _mm_add_pd(uv, step);
                }
            }
        }
    }
}

AVX2 static void source_map(const double *screen, const void *tris, int tris_wide, const void *order,
                            int order_wide, int64_t n_order, const double *attr, int64_t x0, int64_t y0,
                            int64_t h, int64_t w, double sx, double sy, float *flat, int64_t n_flat)
{
    const int64_t ylast = y0 + h - 1, xlast = x0 + w - 1;
    double *pix = (double *)flat;                  /* one (u, v) float pair per pixel */
    double *spill = (double *)(flat + n_flat - 2);
    const V4 first_col = _mm256_set1_pd((double)x0), last_col = _mm256_set1_pd((double)xlast);
    Triangle t;
    for (int64_t oi = 0; oi < n_order; oi++) {
        int64_t k = index_at(order, order_wide, oi);
        int64_t a = index_at(tris, tris_wide, 3 * k), b = index_at(tris, tris_wide, 3 * k + 1);
        int64_t c = index_at(tris, tris_wide, 3 * k + 2);
        /* vertices sorted by y without a branch: the scalar kernel's three conditional swaps */
        __m128d pa = _mm_loadu_pd(screen + 2 * a), pb = _mm_loadu_pd(screen + 2 * b);
        __m128d pc = _mm_loadu_pd(screen + 2 * c);
        __m128d swap = _mm_cmplt_pd(high(pb), high(pa));
        __m128d lo = _mm_blendv_pd(pa, pb, swap), mid = _mm_blendv_pd(pb, pa, swap);
        swap = _mm_cmplt_pd(high(pc), high(mid));
        __m128d m = _mm_blendv_pd(mid, pc, swap), hi = _mm_blendv_pd(pc, mid, swap);
        swap = _mm_and_pd(swap, _mm_cmplt_pd(high(m), high(lo)));
        __m128d q0 = _mm_blendv_pd(lo, m, swap), q1 = _mm_blendv_pd(m, lo, swap);
        double qx0 = _mm_cvtsd_f64(q0), qy0 = _mm_cvtsd_f64(high(q0));
        double qx1 = _mm_cvtsd_f64(q1), qy1 = _mm_cvtsd_f64(high(q1));
        double qx2 = _mm_cvtsd_f64(hi), qy2 = _mm_cvtsd_f64(high(hi));
        int64_t r0 = max_int(ceil_int(qy0 - TOL - 0.5), y0);
        int64_t r1 = min_int(floor_int(qy2 + TOL - 0.5), ylast);
        if (r0 > r1)
            continue;
        double ax = screen[2 * a], ay = screen[2 * a + 1], bx = screen[2 * b], by = screen[2 * b + 1];
        double cx = screen[2 * c], cy = screen[2 * c + 1];
        double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if (area < 1e-12 && area > -1e-12)
            continue;
        double inv = 1.0 / area;
        double ua = attr[2 * a] - sx, ub = attr[2 * b] - sx, uc = attr[2 * c] - sx;
        double va = attr[2 * a + 1] - sy, vb = attr[2 * b + 1] - sy, vc = attr[2 * c + 1] - sy;
        double ux = ((ub - ua) * (cy - ay) - (uc - ua) * (by - ay)) * inv;
        double uy = ((uc - ua) * (bx - ax) - (ub - ua) * (cx - ax)) * inv;
        double vx = ((vb - va) * (cy - ay) - (vc - va) * (by - ay)) * inv;
        double vy = ((vc - va) * (bx - ax) - (vb - va) * (cx - ax)) * inv;
        double uo = ua + ux * (0.5 - ax) + uy * (0.5 - ay);
        double vo = va + vx * (0.5 - ax) + vy * (0.5 - ay);
        t.qx0 = _mm256_set1_pd(qx0); t.qy0 = _mm256_set1_pd(qy0);
        t.qx1 = _mm256_set1_pd(qx1); t.qy1 = _mm256_set1_pd(qy1); t.qy2 = _mm256_set1_pd(qy2);
        t.s02 = _mm256_set1_pd(slope(qx0, qy0, qx2, qy2));
        t.s01 = _mm256_set1_pd(slope(qx0, qy0, qx1, qy1));
        t.s12 = _mm256_set1_pd(slope(qx1, qy1, qx2, qy2));
        t.above1 = _mm256_set1_pd(qy1 - TOL); t.below1 = _mm256_set1_pd(qy1 + TOL);
        t.last = _mm256_set1_pd((double)r1 + 0.5);
        t.uo = _mm256_set1_pd(uo); t.ux = _mm256_set1_pd(ux); t.uy = _mm256_set1_pd(uy);
        t.vo = _mm256_set1_pd(vo); t.vx = _mm256_set1_pd(vx); t.vy = _mm256_set1_pd(vy);
        t.step = _mm256_set_pd(vx, ux, vx, ux);
        triangle_rows(&t, r0, r1, (r0 - y0) * w - x0, w, first_col, last_col, pix, spill);
    }
}

static int cpu_has_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2");
}
#else
#define HAVE_KERNEL 0
static int cpu_has_avx2(void) { return 0; }
#endif

/* a C-contiguous buffer of `kind` ("d", "f" or "i" for int32/int64); 0 with an exception if not */
static int get_buffer(PyObject *obj, Py_buffer *view, char kind, int writable, const char *name)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return 0;
    const char *f = view->format ? view->format : "B";
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    int ok;
    if (kind == 'd')
        ok = (*f == 'd' && view->itemsize == 8);
    else if (kind == 'f')
        ok = (*f == 'f' && view->itemsize == 4);
    else
        ok = (strchr("ilqn", *f) != NULL && (view->itemsize == 4 || view->itemsize == 8));
    if (!ok || f[1] != '\0') {
        PyErr_Format(PyExc_TypeError, "_mapfill.fill: %s has the wrong dtype", name);
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

static PyObject *fill(PyObject *self, PyObject *args)
{
    PyObject *objs[5];
    long long x0, y0, h, w;
    double sx, sy;
    if (!PyArg_ParseTuple(args, "OOOOLLLLddO", &objs[0], &objs[1], &objs[2], &objs[3], &x0, &y0, &h, &w,
                          &sx, &sy, &objs[4]))
        return NULL;
    if (!HAVE_KERNEL || !cpu_has_avx2()) {
        PyErr_SetString(PyExc_RuntimeError, "_mapfill.fill needs an x86-64 CPU with AVX2");
        return NULL;
    }
    static const char kinds[5] = {'d', 'i', 'i', 'd', 'f'};
    static const char *names[5] = {"screen", "triangles", "order", "attr", "the map buffer"};
    Py_buffer views[5];
    int got = 0;
    for (; got < 5; got++)
        if (!get_buffer(objs[got], &views[got], kinds[got], got == 4, names[got]))
            break;
    PyObject *result = NULL;
    /* the map's columns and rows in 32-bit lanes; its float index in 64 bits */
    const long long limit = 1LL << 30;
    if (got < 5) {
    } else if (h <= 0 || w <= 0 || x0 < -limit || y0 < -limit || x0 + w > limit || y0 + h > limit) {
        PyErr_SetString(PyExc_ValueError, "_mapfill.fill: the box is empty or too large");
    } else if (views[4].len / 4 != 2 * h * w + 2) {
        PyErr_SetString(PyExc_ValueError, "_mapfill.fill: the buffer is not 2 h w + 2 floats");
    } else {
#if HAVE_KERNEL
        Py_BEGIN_ALLOW_THREADS
        source_map(views[0].buf, views[1].buf, views[1].itemsize == 8, views[2].buf, views[2].itemsize == 8,
                   views[2].len / views[2].itemsize, views[3].buf, x0, y0, h, w, sx, sy, views[4].buf,
                   views[4].len / 4);
        Py_END_ALLOW_THREADS
#endif
        result = Py_None;
        Py_INCREF(result);
    }
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&views[i]);
    return result;
}

static PyObject *has_avx2(PyObject *self, PyObject *unused)
{
    return PyBool_FromLong(HAVE_KERNEL && cpu_has_avx2());
}

static PyMethodDef methods[] = {
    {"fill", fill, METH_VARARGS,
     "fill(screen, tris, order, attr, x0, y0, h, w, sx, sy, flat): maps._source_map in C (AVX2)."},
    {"has_avx2", has_avx2, METH_NOARGS, "Whether this build and this CPU run fill."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_mapfill", NULL, -1, methods};

PyMODINIT_FUNC PyInit__mapfill(void) { return PyModule_Create(&module); }
