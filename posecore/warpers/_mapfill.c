/* The source-map kernel of posecore.warpers.maps in C with AVX2: the same arithmetic, in the
 * same order, as the numba kernel maps._source_map, so that the two fill bitwise identical maps.
 *
 * Triangles are set up four at a time, one per lane of a 4-double vector, in chunks of CHUNK;
 * then each triangle's rows are drawn four at a time, one row per lane.  Every lane performs
 * exactly the scalar kernel's operations on its triangle or row (no reassociation, no fused
 * multiply-add: build with -ffp-contract=off), so each stored float is the one the numba
 * kernel stores.  A row's first HEAD pixels are stored without a branch, the stores past the
 * span's end into the spill pixel (the buffer's last), as in maps._span.
 *
 * fill(screen, tris, order, attr, x0, y0, h, w, sx, sy, flat) fills the map and returns True, or
 * returns False without touching it when a screen coordinate is not finite or is 2^52 or more in
 * magnitude (maps.py then runs numba); has_avx2() says whether this build and this CPU run the
 * kernel (maps.py falls back to numba when not).
 *
 * The module also holds the sampler of maps.sample_map: sample(src, map, out), bilinear samples
 * of a 4-channel float32 image at such a map, bitwise those of OpenCV 5's cv2.remap (see "The
 * sampler" below), on one thread; has_fma() says whether this build and this CPU run it (AVX2
 * and FMA).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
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

/* Triangles set up four at a time (one per lane) and then drawn one by one, in chunks. */
#define CHUNK 64

/* A chunk of set-up triangles, a field per array: the per-triangle values of maps._source_map. */
typedef struct {
    double qx0[CHUNK], qy0[CHUNK], qx1[CHUNK], qy1[CHUNK], qy2[CHUNK];  /* vertices sorted by y */
    double s02[CHUNK], s01[CHUNK], s12[CHUNK];   /* the edges' dx/dy, each from its lower vertex */
    double above1[CHUNK], below1[CHUNK];         /* vertex 1's row band (within TOL) */
    double last[CHUNK];                          /* the last row's centre */
    double uo[CHUNK], ux[CHUNK], uy[CHUNK], vo[CHUNK], vx[CHUNK], vy[CHUNK];  /* u, v: affine in px, py */
    int32_t r0[CHUNK], r1[CHUNK];                /* first and last rows (r1 < r0: nothing drawn) */
} Chunk;

/* Four vertices (x, y) of `pts` as a vector of x and one of y. */
AVX2 static inline void load4(const double *pts, const int64_t *idx, V4 *x, V4 *y)
{
    V4 lo = _mm256_set_m128d(_mm_loadu_pd(pts + 2 * idx[2]), _mm_loadu_pd(pts + 2 * idx[0]));
    V4 hi = _mm256_set_m128d(_mm_loadu_pd(pts + 2 * idx[3]), _mm_loadu_pd(pts + 2 * idx[1]));
    *x = _mm256_unpacklo_pd(lo, hi);
    *y = _mm256_unpackhi_pd(lo, hi);
}

/* maps._slope in four lanes */
AVX2 static inline V4 slope4(V4 xa, V4 ya, V4 xb, V4 yb)
{
    V4 rising = _mm256_cmp_pd(yb, ya, _CMP_GT_OQ);
    V4 dy = _mm256_blendv_pd(_mm256_set1_pd(1.0), _mm256_sub_pd(yb, ya), rising);
    return _mm256_and_pd(rising, _mm256_div_pd(_mm256_sub_pd(xb, xa), dy));
}

/* Set up four triangles (vertex indices a, b, c per lane) into lanes i .. i + 3 of `ch`. */
AVX2 static void setup4(Chunk *ch, int i, const double *screen, const double *attr, const int64_t *a,
                        const int64_t *b, const int64_t *c, double sx, double sy, int64_t y0, int64_t ylast)
{
    const V4 tol = _mm256_set1_pd(TOL), half = _mm256_set1_pd(0.5);
    V4 ax, ay, bx, by, cx, cy;
    load4(screen, a, &ax, &ay); load4(screen, b, &bx, &by); load4(screen, c, &cx, &cy);
    /* vertices sorted by y: the scalar kernel's three conditional swaps, lane by lane */
    V4 swap = _mm256_cmp_pd(by, ay, _CMP_LT_OQ);
    V4 lx = _mm256_blendv_pd(ax, bx, swap), ly = _mm256_blendv_pd(ay, by, swap);
    V4 mx = _mm256_blendv_pd(bx, ax, swap), my = _mm256_blendv_pd(by, ay, swap);
    swap = _mm256_cmp_pd(cy, my, _CMP_LT_OQ);
    V4 nx = _mm256_blendv_pd(mx, cx, swap), ny = _mm256_blendv_pd(my, cy, swap);
    V4 qx2 = _mm256_blendv_pd(cx, mx, swap), qy2 = _mm256_blendv_pd(cy, my, swap);
    swap = _mm256_and_pd(swap, _mm256_cmp_pd(ny, ly, _CMP_LT_OQ));
    V4 qx0 = _mm256_blendv_pd(lx, nx, swap), qy0 = _mm256_blendv_pd(ly, ny, swap);
    V4 qx1 = _mm256_blendv_pd(nx, lx, swap), qy1 = _mm256_blendv_pd(ny, ly, swap);
    /* rows: max(ceil(qy0 - TOL - 0.5), y0) .. min(floor(qy2 + TOL - 0.5), ylast), kept within
     * y0 - 1 .. ylast + 1 for 32 bits; a nan last row stays nan (nothing drawn, as in numba) */
    V4 r0 = _mm256_min_pd(_mm256_max_pd(_mm256_round_pd(_mm256_sub_pd(_mm256_sub_pd(qy0, tol), half),
                                                        _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC),
                                        _mm256_set1_pd((double)y0)),
                          _mm256_set1_pd((double)ylast + 1.0));
    V4 r1 = _mm256_max_pd(_mm256_set1_pd((double)y0 - 1.0),
                          _mm256_min_pd(_mm256_set1_pd((double)ylast),
                                        _mm256_round_pd(_mm256_sub_pd(_mm256_add_pd(qy2, tol), half),
                                                        _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC)));
    V4 area = _mm256_sub_pd(_mm256_mul_pd(_mm256_sub_pd(bx, ax), _mm256_sub_pd(cy, ay)),
                            _mm256_mul_pd(_mm256_sub_pd(by, ay), _mm256_sub_pd(cx, ax)));
    V4 flat = _mm256_and_pd(_mm256_cmp_pd(area, _mm256_set1_pd(1e-12), _CMP_LT_OQ),
                            _mm256_cmp_pd(area, _mm256_set1_pd(-1e-12), _CMP_GT_OQ));
    __m128i first = _mm256_cvttpd_epi32(r0);
    __m128i lastrow = _mm256_cvttpd_epi32(r1);
    /* a degenerate triangle draws nothing: last row before the first */
    lastrow = _mm_blendv_epi8(lastrow, _mm_sub_epi32(first, _mm_set1_epi32(1)),
                              _mm256_cvtpd_epi32(_mm256_and_pd(flat, _mm256_set1_pd(-1.0))));
    _mm_storeu_si128((__m128i *)(ch->r0 + i), first);
    _mm_storeu_si128((__m128i *)(ch->r1 + i), lastrow);
    V4 inv = _mm256_div_pd(_mm256_set1_pd(1.0), area);
    V4 ua, va, ub, vb, uc, vc;
    load4(attr, a, &ua, &va); load4(attr, b, &ub, &vb); load4(attr, c, &uc, &vc);
    const V4 vsx = _mm256_set1_pd(sx), vsy = _mm256_set1_pd(sy);
    ua = _mm256_sub_pd(ua, vsx); ub = _mm256_sub_pd(ub, vsx); uc = _mm256_sub_pd(uc, vsx);
    va = _mm256_sub_pd(va, vsy); vb = _mm256_sub_pd(vb, vsy); vc = _mm256_sub_pd(vc, vsy);
    V4 bax = _mm256_sub_pd(bx, ax), bay = _mm256_sub_pd(by, ay);
    V4 cax = _mm256_sub_pd(cx, ax), cay = _mm256_sub_pd(cy, ay);
    V4 uba = _mm256_sub_pd(ub, ua), uca = _mm256_sub_pd(uc, ua);
    V4 vba = _mm256_sub_pd(vb, va), vca = _mm256_sub_pd(vc, va);
    V4 ux = _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(uba, cay), _mm256_mul_pd(uca, bay)), inv);
    V4 uy = _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(uca, bax), _mm256_mul_pd(uba, cax)), inv);
    V4 vx = _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(vba, cay), _mm256_mul_pd(vca, bay)), inv);
    V4 vy = _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(vca, bax), _mm256_mul_pd(vba, cax)), inv);
    V4 hax = _mm256_sub_pd(half, ax), hay = _mm256_sub_pd(half, ay);
    _mm256_storeu_pd(ch->uo + i, _mm256_add_pd(_mm256_add_pd(ua, _mm256_mul_pd(ux, hax)), _mm256_mul_pd(uy, hay)));
    _mm256_storeu_pd(ch->vo + i, _mm256_add_pd(_mm256_add_pd(va, _mm256_mul_pd(vx, hax)), _mm256_mul_pd(vy, hay)));
    _mm256_storeu_pd(ch->ux + i, ux); _mm256_storeu_pd(ch->uy + i, uy);
    _mm256_storeu_pd(ch->vx + i, vx); _mm256_storeu_pd(ch->vy + i, vy);
    _mm256_storeu_pd(ch->qx0 + i, qx0); _mm256_storeu_pd(ch->qy0 + i, qy0);
    _mm256_storeu_pd(ch->qx1 + i, qx1); _mm256_storeu_pd(ch->qy1 + i, qy1);
    _mm256_storeu_pd(ch->qy2 + i, qy2);
    _mm256_storeu_pd(ch->s02 + i, slope4(qx0, qy0, qx2, qy2));
    _mm256_storeu_pd(ch->s01 + i, slope4(qx0, qy0, qx1, qy1));
    _mm256_storeu_pd(ch->s12 + i, slope4(qx1, qy1, qx2, qy2));
    _mm256_storeu_pd(ch->above1 + i, _mm256_sub_pd(qy1, tol));
    _mm256_storeu_pd(ch->below1 + i, _mm256_add_pd(qy1, tol));
    _mm256_storeu_pd(ch->last + i, _mm256_add_pd(r1, half));
}

/* The rows of triangle i of the chunk, four at a time. */
AVX2 static void triangle_rows(const Chunk *ch, int i, int64_t row, int64_t w, V4 first_col, V4 last_col,
                               double *pix, double *spill)
{
#define B(field) _mm256_broadcast_sd(ch->field + i)
    const V4 lane = _mm256_set_pd(3.5, 2.5, 1.5, 0.5), tol = _mm256_set1_pd(TOL);
    const V4 half = _mm256_set1_pd(0.5), one = _mm256_set1_pd(1.0);
    const V4 qx0 = B(qx0), qy0 = B(qy0), qx1 = B(qx1), qy1 = B(qy1), qy2 = B(qy2);
    const V4 ux = B(ux), vx = B(vx);
    const int64_t r1 = ch->r1[i];
    for (int64_t base = ch->r0[i]; base <= r1; base += 4, row += 4 * w) {
        /* the rows' centres: r + 0.5 exactly, as the scalar kernel's yc */
        V4 yc = _mm256_add_pd(_mm256_set1_pd((double)base), lane);
        V4 ycl = _mm256_min_pd(_mm256_max_pd(yc, qy0), qy2);
        /* the long edge 0-2 and the short edges 0-1 and 1-2 at the row, each from its lower vertex */
        V4 xa = _mm256_add_pd(qx0, _mm256_mul_pd(_mm256_sub_pd(ycl, qy0), B(s02)));
        V4 xb = _mm256_add_pd(qx0, _mm256_mul_pd(_mm256_sub_pd(_mm256_min_pd(ycl, qy1), qy0), B(s01)));
        V4 xc = _mm256_add_pd(qx1, _mm256_mul_pd(_mm256_sub_pd(_mm256_max_pd(ycl, qy1), qy1), B(s12)));
        /* below vertex 1 the span lies between edges 0-2 and 0-1, above it between 0-2 and 1-2,
         * at it (within TOL) between all three edges and the vertex */
        V4 below = _mm256_cmp_pd(yc, B(above1), _CMP_LT_OQ), above = _mm256_cmp_pd(yc, B(below1), _CMP_NLE_UQ);
        V4 e1 = _mm256_blendv_pd(xb, xc, above), e2 = _mm256_blendv_pd(xc, xb, below);
        V4 e3 = _mm256_blendv_pd(_mm256_blendv_pd(qx1, xc, above), xb, below);
        V4 xl = _mm256_min_pd(_mm256_min_pd(_mm256_min_pd(xa, e1), e2), e3);
        V4 xr = _mm256_max_pd(_mm256_max_pd(_mm256_max_pd(xa, e1), e2), e3);
        /* the span's first and last columns; a nan end gives an empty span, as in numba */
        V4 c0 = _mm256_max_pd(_mm256_round_pd(_mm256_sub_pd(_mm256_sub_pd(xl, tol), half),
                                              _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC), first_col);
        V4 c1 = _mm256_min_pd(last_col, _mm256_round_pd(_mm256_sub_pd(_mm256_add_pd(xr, tol), half),
                                                        _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
        /* pixels in the span; none in the lanes past the triangle's last row */
        V4 in_triangle = _mm256_cmp_pd(yc, B(last), _CMP_LE_OQ);
        V4 count = _mm256_and_pd(in_triangle, _mm256_add_pd(_mm256_sub_pd(c1, c0), one));
        int32_t c0s[4], ns[4];
        __m128i n32 = _mm256_cvttpd_epi32(count);
        _mm_storeu_si128((__m128i *)c0s, _mm256_cvttpd_epi32(c0));
        _mm_storeu_si128((__m128i *)ns, n32);
        V4 py = _mm256_sub_pd(yc, half);
        V4 u = _mm256_add_pd(_mm256_add_pd(B(uo), _mm256_mul_pd(ux, c0)), _mm256_mul_pd(B(uy), py));
        V4 v = _mm256_add_pd(_mm256_add_pd(B(vo), _mm256_mul_pd(vx, c0)), _mm256_mul_pd(B(vy), py));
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
            u = _mm256_add_pd(u, ux);
            v = _mm256_add_pd(v, vx);
        }
        if (_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(n32, _mm_set1_epi32(HEAD))))) {
            double us[4], vs[4];
            _mm256_storeu_pd(us, u);
            _mm256_storeu_pd(vs, v);
            __m128d step = _mm_set_pd(ch->vx[i], ch->ux[i]);
            for (int r = 0; r < 4; r++) {
                __m128d uv = _mm_set_pd(vs[r], us[r]);
                for (int64_t j = HEAD; j < ns[r]; j++) {
                    _mm_storel_pd(p[r] + j, _mm_castps_pd(_mm_cvtpd_ps(uv)));
                    uv = _mm_add_pd(uv, step);
                }
            }
        }
    }
#undef B
}

AVX2 static void source_map(const double *screen, const void *tris, int tris_wide, const void *order,
                            int order_wide, int64_t n_order, const double *attr, int64_t x0, int64_t y0,
                            int64_t h, int64_t w, double sx, double sy, float *flat, int64_t n_flat)
{
    const int64_t ylast = y0 + h - 1, xlast = x0 + w - 1;
    double *pix = (double *)flat;                  /* one (u, v) float pair per pixel */
    double *spill = (double *)(flat + n_flat - 2);
    const V4 first_col = _mm256_set1_pd((double)x0), last_col = _mm256_set1_pd((double)xlast);
    Chunk ch;
    for (int64_t start = 0; start < n_order; start += CHUNK) {
        int n = n_order - start < CHUNK ? (int)(n_order - start) : CHUNK;
        for (int i = 0; i < n; i += 4) {
            int64_t a[4], b[4], c[4];
            for (int l = 0; l < 4; l++) {
                /* lanes past the last triangle repeat it (set up, never drawn) */
                int64_t k = index_at(order, order_wide, start + (i + l < n ? i + l : n - 1));
                a[l] = index_at(tris, tris_wide, 3 * k);
                b[l] = index_at(tris, tris_wide, 3 * k + 1);
                c[l] = index_at(tris, tris_wide, 3 * k + 2);
            }
            setup4(&ch, i, screen, attr, a, b, c, sx, sy, y0, ylast);
        }
        for (int i = 0; i < n; i++)
            if (ch.r0[i] <= ch.r1[i])
                triangle_rows(&ch, i, (ch.r0[i] - y0) * w - x0, w, first_col, last_col, pix, spill);
    }
}

/* Whether every coordinate of `screen` is finite and below 2^52 in magnitude: the range in which
 * the kernel's float-to-integer conversions agree with numba's (which turns a nan, an infinity
 * or a magnitude of 2^63 and more into the smallest int64). */
AVX2 static int in_range(const double *screen, int64_t n)
{
    const V4 limit = _mm256_set1_pd(4503599627370496.0), sign = _mm256_set1_pd(-0.0);
    V4 ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    int64_t i = 0;
    for (; i + 4 <= n; i += 4)
        ok = _mm256_and_pd(ok, _mm256_cmp_pd(_mm256_andnot_pd(sign, _mm256_loadu_pd(screen + i)), limit, _CMP_LT_OQ));
    int all = _mm256_movemask_pd(ok) == 15;
    for (; i < n; i++)
        all &= (screen[i] < 4503599627370496.0 && screen[i] > -4503599627370496.0);
    return all;
}

/* ---- The sampler: bilinear samples of a 4-channel float32 image at a source map ----
 *
 * sample(src, map, out) computes, pixel by pixel, what OpenCV 5's cv2.remap(src, map, None,
 * INTER_LINEAR, BORDER_CONSTANT, 0) computes for a float32 image of 4 channels and an
 * interleaved float32 map (established by experiment, held by tests/test_sampler.py):
 *   ix = floor(x), iy = floor(y) (integers), fx = x - ix, fy = y - iy (float32, exact; -0.0 - 0 is -0.0);
 *   a pixel with ix outside -1 .. W - 1 or iy outside -1 .. H - 1 is 0 (no tap inside);
 *   otherwise each tap outside the image counts 0 and, channel by channel, in fused
 *   multiply-adds: top = fma(fx, p01 - p00, p00), bottom = fma(fx, p11 - p10, p10),
 *   out = fma(fy, bottom - top, top).
 * The FMAs are intrinsics: -ffp-contract=off keeps them and contracts nothing else.  A
 * coordinate that is not finite samples 0 (OpenCV gives 0 or nan there, depending on the
 * pixels around it).
 *
 * Eight pixels at a time: their coordinates, their class (every tap inside, some, none) and
 * their taps' offsets in 8-lane vectors; the taps of two pixels in one 8-lane vector (four
 * channels each), so that one FMA blends two pixels.  A group whose pixels each have all
 * their taps inside or none (the part's inside, its silhouette, the empty corners) takes that
 * path, its empty pixels masked to 0; a group with a pixel whose taps straddle the image's
 * border goes pixel by pixel.  Offsets are 32-bit: the caller keeps the image below 2^31
 * floats.  No temporaries through memory: on Zen 3 a scalar load of a vector just stored
 * waits for the store.
 */
#define SAMPLE __attribute__((target("avx2,fma")))

SAMPLE static inline __m128 lerp4(__m128 p00, __m128 p01, __m128 p10, __m128 p11, __m128 fx, __m128 fy)
{
    __m128 top = _mm_fmadd_ps(fx, _mm_sub_ps(p01, p00), p00);
    __m128 bottom = _mm_fmadd_ps(fx, _mm_sub_ps(p11, p10), p10);
    return _mm_fmadd_ps(fy, _mm_sub_ps(bottom, top), top);
}

SAMPLE static inline __m256 lerp8(__m256 p00, __m256 p01, __m256 p10, __m256 p11, __m256 fx, __m256 fy)
{
    __m256 top = _mm256_fmadd_ps(fx, _mm256_sub_ps(p01, p00), p00);
    __m256 bottom = _mm256_fmadd_ps(fx, _mm256_sub_ps(p11, p10), p10);
    return _mm256_fmadd_ps(fy, _mm256_sub_ps(bottom, top), top);
}

/* two 4-float pixels: p in the low half, q in the high one */
SAMPLE static inline __m256 pair(const float *p, const float *q)
{
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p)), _mm_loadu_ps(q), 1);
}

/* The pixels of a group with taps straddling the image's border, one by one: each tap
 * outside counts 0. */
SAMPLE __attribute__((noinline)) static void straddling(const float *src, int64_t w, int64_t h, __m256 fx, __m256 fy,
                                                        __m256i ixv, __m256i iyv, int any, float *o)
{
    int32_t ix[8], iy[8];
    float fxs[8], fys[8];
    _mm256_storeu_si256((__m256i *)ix, ixv);
    _mm256_storeu_si256((__m256i *)iy, iyv);
    _mm256_storeu_ps(fxs, fx);
    _mm256_storeu_ps(fys, fy);
    const __m128 zero = _mm_setzero_ps();
    for (int k = 0; k < 8; k++) {
        __m128 r = zero;
        if (any >> k & 1) {
#define TAP(r, c) ((r) >= 0 && (r) < h && (c) >= 0 && (c) < w ? _mm_loadu_ps(src + ((int64_t)(r) * w + (c)) * 4) : zero)
            r = lerp4(TAP(iy[k], ix[k]), TAP(iy[k], ix[k] + 1), TAP(iy[k] + 1, ix[k]), TAP(iy[k] + 1, ix[k] + 1),
                      _mm_set1_ps(fxs[k]), _mm_set1_ps(fys[k]));
#undef TAP
        }
        _mm_storeu_ps(o + 4 * k, r);
    }
}

/* n8 groups of eight pixels: coordinates (x, y) at map, samples (4 floats) to out. */
SAMPLE static void sample_groups(const float *src, int64_t w, int64_t h, const float *map, float *out, int64_t n8)
{
    const __m256 zero = _mm256_setzero_ps(), minus1 = _mm256_set1_ps(-1.0f);
    /* w - 1, h - 1, w, h exact in float32: the caller keeps them below 2^24 */
    const __m256 wlast = _mm256_set1_ps((float)(w - 1)), hlast = _mm256_set1_ps((float)(h - 1));
    const __m256 wend = _mm256_set1_ps((float)w), hend = _mm256_set1_ps((float)h);
    const int64_t row = 4 * w;
    const __m256i rowv = _mm256_set1_epi32((int32_t)row);
    /* lanes k and k + 1, four times each: the fractions (and the mask) of the pair k, k + 1 */
    const __m256i s01 = _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1), s23 = _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3);
    const __m256i s45 = _mm256_setr_epi32(4, 4, 4, 4, 5, 5, 5, 5), s67 = _mm256_setr_epi32(6, 6, 6, 6, 7, 7, 7, 7);
    for (int64_t g = 0; g < n8; g++, map += 16, out += 32) {
        __m256 a = _mm256_loadu_ps(map), b = _mm256_loadu_ps(map + 8);
        /* x0 x1 x4 x5 | x2 x3 x6 x7, then in pixel order (likewise y) */
        __m256 x = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0x88)), 0xD8));
        __m256 y = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0xDD)), 0xD8));
        /* every tap inside: 0 <= x < w - 1 and 0 <= y < h - 1 (a nan: no) */
        __m256 all = _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(x, zero, _CMP_GE_OQ), _mm256_cmp_ps(x, wlast, _CMP_LT_OQ)),
                                   _mm256_and_ps(_mm256_cmp_ps(y, zero, _CMP_GE_OQ), _mm256_cmp_ps(y, hlast, _CMP_LT_OQ)));
        int inside = _mm256_movemask_ps(all);
        int masked = 0;
        if (inside != 0xFF) {
            /* some tap inside: -1 <= x < w and -1 <= y < h, floor(x) in -1 .. w - 1 */
            __m256 some = _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(x, minus1, _CMP_GE_OQ), _mm256_cmp_ps(x, wend, _CMP_LT_OQ)),
                                        _mm256_and_ps(_mm256_cmp_ps(y, minus1, _CMP_GE_OQ), _mm256_cmp_ps(y, hend, _CMP_LT_OQ)));
            int any = _mm256_movemask_ps(some);
            if (!any) {
                _mm256_storeu_ps(out, zero); _mm256_storeu_ps(out + 8, zero);
                _mm256_storeu_ps(out + 16, zero); _mm256_storeu_ps(out + 24, zero);
                continue;
            }
            if (any != inside) {
                __m256i ix = _mm256_cvttps_epi32(_mm256_floor_ps(x)), iy = _mm256_cvttps_epi32(_mm256_floor_ps(y));
                straddling(src, w, h, _mm256_sub_ps(x, _mm256_cvtepi32_ps(ix)), _mm256_sub_ps(y, _mm256_cvtepi32_ps(iy)),
                           ix, iy, any, out);
                continue;
            }
            masked = 1;   /* pixels with every tap inside or none */
        }
        /* the fractions against the integers, as OpenCV: x = -0.0 gives fx = -0.0 */
        __m256i ix = _mm256_cvttps_epi32(_mm256_floor_ps(x)), iy = _mm256_cvttps_epi32(_mm256_floor_ps(y));
        __m256 fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(ix)), fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(iy));
        __m256i off = _mm256_add_epi32(_mm256_mullo_epi32(iy, rowv), _mm256_slli_epi32(ix, 2));
        if (masked)   /* the empty pixels read pixel 0 (some pixel is inside: w, h >= 2) */
            off = _mm256_and_si256(off, _mm256_castps_si256(all));
        __m128i lo = _mm256_castsi256_si128(off), hi = _mm256_extracti128_si256(off, 1);
        int64_t q0 = _mm_cvtsi128_si64(lo), q1 = _mm_extract_epi64(lo, 1);
        int64_t q2 = _mm_cvtsi128_si64(hi), q3 = _mm_extract_epi64(hi, 1);
#define PAIR(q, sel, k) { \
            const float *p = src + (int32_t)(q), *r = src + ((q) >> 32); \
            __m256 v = lerp8(pair(p, r), pair(p + 4, r + 4), pair(p + row, r + row), pair(p + row + 4, r + row + 4), \
                             _mm256_permutevar8x32_ps(fx, sel), _mm256_permutevar8x32_ps(fy, sel)); \
            if (masked) \
                v = _mm256_and_ps(v, _mm256_permutevar8x32_ps(all, sel)); \
            _mm256_storeu_ps(out + 8 * (k), v); }
        PAIR(q0, s01, 0) PAIR(q1, s23, 1) PAIR(q2, s45, 2) PAIR(q3, s67, 3)
#undef PAIR
    }
}

/* n pixels: coordinates (x, y) at map, samples (4 floats) to out */
SAMPLE static void sample_map(const float *src, int64_t h, int64_t w, const float *map, float *out, int64_t n)
{
    int64_t n8 = n / 8;
    sample_groups(src, w, h, map, out, n8);
    if (8 * n8 < n) {
        /* the last pixels, padded with ones no tap of which is inside */
        float m[16], o[32];
        for (int k = 0; k < 16; k++)
            m[k] = -16.0f;
        memcpy(m, map + 16 * n8, (size_t)(n - 8 * n8) * 2 * sizeof(float));
        sample_groups(src, w, h, m, o, 1);
        memcpy(out + 32 * n8, o, (size_t)(n - 8 * n8) * 4 * sizeof(float));
    }
}

static int cpu_has_fma(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

static int cpu_has_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2");
}
#else
#define HAVE_KERNEL 0
static int cpu_has_avx2(void) { return 0; }
static int cpu_has_fma(void) { return 0; }
#endif

/* a C-contiguous buffer of `kind` ("d", "f" or "i" for int32/int64); 0 with an exception if not */
static int get_buffer(PyObject *obj, Py_buffer *view, char kind, int writable, const char *name,
                      const char *fn)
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
        PyErr_Format(PyExc_TypeError, "_mapfill.%s: %s has the wrong dtype", fn, name);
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
        if (!get_buffer(objs[got], &views[got], kinds[got], got == 4, names[got], "fill"))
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
        int filled = 0;
#if HAVE_KERNEL
        Py_BEGIN_ALLOW_THREADS
        filled = in_range(views[0].buf, views[0].len / 8);
        if (filled)
            source_map(views[0].buf, views[1].buf, views[1].itemsize == 8, views[2].buf, views[2].itemsize == 8,
                       views[2].len / views[2].itemsize, views[3].buf, x0, y0, h, w, sx, sy, views[4].buf,
                       views[4].len / 4);
        Py_END_ALLOW_THREADS
#endif
        result = PyBool_FromLong(filled);
    }
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&views[i]);
    return result;
}

/* whether the memory of two buffers overlaps */
static int overlap(const Py_buffer *a, const Py_buffer *b)
{
    const char *p = a->buf, *q = b->buf;
    return p < q + b->len && q < p + a->len;
}

static PyObject *sample(PyObject *self, PyObject *args)
{
    PyObject *objs[3];
    if (!PyArg_ParseTuple(args, "OOO", &objs[0], &objs[1], &objs[2]))
        return NULL;
    if (!HAVE_KERNEL || !cpu_has_fma()) {
        PyErr_SetString(PyExc_RuntimeError, "_mapfill.sample needs an x86-64 CPU with AVX2 and FMA");
        return NULL;
    }
    static const char *names[3] = {"src", "the map", "out"};
    Py_buffer views[3];
    int got = 0;
    for (; got < 3; got++)
        if (!get_buffer(objs[got], &views[got], 'f', got == 2, names[got], "sample"))
            break;
    PyObject *result = NULL;
    /* the image's columns and rows exact in float32, its floats' offsets in 32 bits */
    const long long limit = 1 << 24, floats = 1LL << 31;
    if (got < 3) {
    } else if (views[0].ndim != 3 || views[0].shape[2] != 4 || views[1].ndim != 3 || views[1].shape[2] != 2 ||
               views[2].ndim != 3 || views[2].shape[0] != views[1].shape[0] || views[2].shape[1] != views[1].shape[1] ||
               views[2].shape[2] != 4) {
        PyErr_SetString(PyExc_ValueError, "_mapfill.sample needs src (H, W, 4), a map (h, w, 2) and out (h, w, 4)");
    } else if (overlap(&views[2], &views[0]) || overlap(&views[2], &views[1])) {
        PyErr_SetString(PyExc_ValueError, "_mapfill.sample: out overlaps src or the map");
    } else {
        int done = 0;
        const Py_ssize_t sh = views[0].shape[0], sw = views[0].shape[1];
        if (sh > 0 && sw > 0 && sh < limit && sw < limit && 4LL * sh * sw < floats) {
#if HAVE_KERNEL
            Py_BEGIN_ALLOW_THREADS
            sample_map(views[0].buf, sh, sw, views[1].buf, views[2].buf, views[1].shape[0] * views[1].shape[1]);
            Py_END_ALLOW_THREADS
#endif
            done = 1;
        }
        result = PyBool_FromLong(done);
    }
    for (int i = 0; i < got; i++)
        PyBuffer_Release(&views[i]);
    return result;
}

static PyObject *has_fma(PyObject *self, PyObject *unused)
{
    return PyBool_FromLong(HAVE_KERNEL && cpu_has_fma());
}

static PyObject *has_avx2(PyObject *self, PyObject *unused)
{
    return PyBool_FromLong(HAVE_KERNEL && cpu_has_avx2());
}

static PyMethodDef methods[] = {
    {"fill", fill, METH_VARARGS,
     "fill(screen, tris, order, attr, x0, y0, h, w, sx, sy, flat) -> bool: maps._source_map in C (AVX2);\n"
     "False (the map untouched) when a screen coordinate is not finite or not below 2**52 in magnitude."},
    {"sample", sample, METH_VARARGS,
     "sample(src, map, out) -> bool: out (h, w, 4) = cv2.remap(src (H, W, 4), map (h, w, 2), None, INTER_LINEAR,\n"
     "BORDER_CONSTANT, 0), bitwise where the map is finite (0 where not); all float32, C-contiguous.\n"
     "False (out untouched) when src is empty, has 2**24 rows or columns or more, or 2**31 floats or more."},
    {"has_avx2", has_avx2, METH_NOARGS, "Whether this build and this CPU run fill."},
    {"has_fma", has_fma, METH_NOARGS, "Whether this build and this CPU run sample (AVX2 and FMA)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_mapfill", NULL, -1, methods};

PyMODINIT_FUNC PyInit__mapfill(void) { return PyModule_Create(&module); }
