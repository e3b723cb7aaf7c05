// Smallest root in [0,1] of a Bernstein polynomial, in REAL precision:
// ROOT_METHOD AS_ROOT_KNOT is Moerken-Reimers knot insertion, AS_ROOT_BEZIER
// Bezier subdivision.
// Both estimate multiplicity from clusters of control polygon zeros (knot
// insertion through the Bezier steps it hands a crawl to) and then solve
// the (m-1)-th derivative (see src/roots.c for the reasoning).

#if defined(REAL_IS_DOUBLE)
#define TOL 1e-12
#define EPS 2.2e-16
#else
#define TOL 1e-5
#define EPS 1.2e-7
#endif
#define BEZ_MAXIT 40
// Preconditioning: Newton steps from the neighbouring rays' root.
#define PRE_NEWTON 4

// The same polynomial on [a, b] (0 <= a < b).
void bern_restrict(REAL c[N], REAL a, REAL b, out REAL o[N])
{
    o = c;
    bern_left(o, b);
    bern_right(o, a / b);
}

const int R_NONE = 0, R_FOUND = 1, R_UNCERTAIN = 2, R_MULTIPLE = 3;

// Converged when the error of x, bounded from the last two steps as for a
// sequence whose steps shrink by their last ratio, is below TOL (a slow
// crawl with small steps does not count), or when the step is rounding
// noise.
bool converged(REAL x, REAL prev, REAL step)
{
    REAL d = abs(x - prev);
    if (!(prev >= 0.0))
        return false;
    REAL ratio = step != 0.0 ? min(d / abs(step), REAL(0.99)) : REAL(0.5);
    return d <= 0.25 * TOL || d * ratio / (1.0 - ratio) <= TOL;
}

// The iterates crawl towards a multiple root if the polygon shows more
// zeros within reach of the current one; then [lo, hi] brackets them. A
// zero counts if its polygon segment starts within reach (no divisions).
bool multiple_suspected(REAL cp[N], REAL a0, REAL span, REAL xl, REAL step,
                        REAL ratio, out REAL lo, out REAL hi, out int m)
{
    REAL reach = 3.0 * abs(step);
    REAL limit = REAL(DEG) * (xl + reach), last = xl;
    m = 0;
    for (int i = 0; i < DEG; i++) {
        bool change = cp[i] != 0.0 && cp[i + 1] != 0.0 &&
                      (cp[i] < 0.0) != (cp[i + 1] < 0.0);
        if (change && REAL(i) <= limit) {
            last = max(last, REAL(i + 1) / REAL(DEG));
            m++;
        }
    }
    REAL pad = 4.0 * abs(step) + (last - xl);
    lo = a0 + span * (xl - pad);
    hi = a0 + span * (last + pad);
    m = min(m, DEG);
    return m >= 2;
}

// Bezier subdivision at the polygon's first zero. Left pieces come first;
// when a piece [a, b] turns out to hold no root, everything left of b has
// been ruled out, so the search goes on in [b, 1] (no stack needed).
REAL root_bezier(REAL c0[N], bool mult, out int status, out REAL lo,
                 out REAL hi, out int m, inout int iters)
{
    REAL cc[N] = c0;
    REAL a = 0.0, b = 1.0, prev = -1.0, step = 0.0, x = 0.0;
    int slow = 0; // consecutive steps that shrank by less than 0.4
    lo = hi = 0.0;
    m = 1;
    for (int it = 0; it < BEZ_MAXIT; it++) {
        iters++;
        REAL xl;
        if (!first_zero_uniform(cc, xl)) {
            if (b >= 1.0) {
                status = R_NONE;
                return -1.0;
            }
            a = b;
            b = 1.0;
            cc = c0;
            bern_right(cc, a);
            prev = -1.0;
            step = 0.0;
            continue;
        }
        x = a + xl * (b - a);
        if (xl <= 0.0 || xl >= 1.0 || converged(x, prev, step) ||
            b - a <= TOL) {
            status = R_FOUND;
            return x;
        }
        // Only a crawl (steps shrinking slowly) can mean a multiple root.
        REAL ratio = step != 0.0 ? abs((x - prev) / step) : REAL(0.0);
        slow = ratio > 0.4 && abs(x - prev) > 8.0 * TOL ? slow + 1 : 0;
        if (mult && prev >= 0.0 && slow >= 3 &&
            multiple_suspected(cc, a, b - a, xl, (x - prev) / (b - a), ratio,
                               lo, hi, m)) {
            status = R_MULTIPLE;
            return x;
        }
        REAL L[N], R[N];
        bern_split(cc, xl, L, R);
        if (has_sign_change(L)) {
            b = x;
            cc = L;
        } else {
            a = x;
            cc = R;
        }
        step = prev >= 0.0 ? x - prev : 0.0;
        prev = x;
    }
    status = R_UNCERTAIN;
    return x;
}

#if ROOT_METHOD == AS_ROOT_KNOT
#define KA (DEG - 1)
// Crawling steps (shrinking by less than 0.4) after which single
// insertions hand the search to Bezier steps (docs/DESIGN.md, "Root
// finder": after 1 the fewest iterations, 6.5 per pixel for the sextic).
#define KNOT_CRAWL 1
// Moerken-Reimers: insert the polygon's first zero as a knot, repeat.
//
// Every coefficient is a blossom value c[j] = P(u[j..j+DEG-1]) of the one
// polynomial P, so a run of knots with its coefficients is a complete
// description wherever it reaches. The window keeps KW = 2 DEG + 2 of them
// with the first sign change at slot KA = DEG - 1: P has no zero left of
// u[KA] (its B-splines there all have one sign), inserting the zero x
// changes only slots 1..2 DEG - 1 (x lies below u[2 DEG - 1]), and the
// slots further right are P's end padding P(b, ..., b) as long as the last
// slot's knots are all b ("complete"). When the sign change moves right the
// window shifts left by one, which rules out one more knot interval. When
// the window cannot go on (its valid part lost its sign change, or became
// too short after shifts), the search restarts from c0 restricted to
// [a, b], a the point ruled out so far; a piece [a, b] without a sign
// change sends the search to [b, 1] as in Bezier subdivision. When the
// iterates crawl (a near miss's dip, a cluster, the slow start of single
// insertions at high degree) it returns R_UNCERTAIN with lo = u[KA], and
// root_search goes on inserting the zero DEG times a step. All indices
// are constant (src/gl_kernels.c writes the loops out).
REAL root_knot(REAL c0[N], out int status, out REAL lo, out REAL hi,
               out int m, inout int iters)
{
    REAL c[KW], u[KT], cb[N];
    REAL a = 0.0, b = 1.0, cend = 0.0, prev = -1.0, step = 0.0, x = 0.0;
    bool fresh = true;
    int nv = KW, slow = 0; // valid slots from the left, crawling steps
    lo = hi = 0.0;
    m = 1;
    for (int it = 0; it < KMAX; it++) {
        iters++;
        if (fresh) {
            cb = c0;
            if (a > 0.0 || b < 1.0)
                bern_restrict(c0, a, b, cb);
            fresh = false;
            nv = KW;
            prev = -1.0;
            step = 0.0;
            slow = 0;
            int i0 = first_change(cb);
            if (cb[0] == 0.0) {
                status = R_FOUND;
                return a;
            }
            if (i0 < 0) {
                if (b >= 1.0) {
                    status = R_NONE;
                    return -1.0;
                }
                a = b;
                b = 1.0;
                fresh = true;
                continue;
            }
            knot_window(cb, a, b, KA - i0, c, u);
            cend = cb[DEG];
        }
        bool complete = u[KW - 1] == b;
        if (complete)
            nv = KW;
        int i = knot_first_change(c, nv);
        if (i < 0) {
            // no zero on [u[KA], u[nv - 1]], nor left of it
            if (complete && b >= 1.0) {
                status = R_NONE;
                return -1.0;
            }
            REAL na = complete ? b : u[2 * DEG - 1];
            if (complete)
                b = 1.0;
            if (na > a)
                a = na;
            else
                b = 0.5 * (a + b);
            fresh = true;
            continue;
        }
        if (i > KA) {
            knot_shift(c, u, cend, b);
            if (!complete)
                nv--;
            if (i > KA + 1)
                continue; // the sign change moved further: shift again
        }
        if (nv < 2 * DEG) {
            // too few valid slots for an insertion: restart right of u[KA]
            if (u[KA] > a)
                a = u[KA];
            else
                b = 0.5 * (a + b);
            fresh = true;
            continue;
        }
        REAL g0, g1;
        knot_greville(u, g0, g1);
        REAL s = c[KA + 1] == 0.0 ? REAL(1.0) : c[KA] / (c[KA] - c[KA + 1]);
        x = g0 + s * (g1 - g0);
#ifdef ROOT_TRACE
        ROOT_TRACE(x); // a test records the iterates
#endif
        if (x <= 0.0 || x >= 1.0) {
            status = R_FOUND;
            return clamp(x, REAL(0.0), REAL(1.0));
        }
        // The iterates of single insertions need not shrink regularly, so
        // a small step or a short polygon segment only proposes x; a Newton
        // step confirms that a root of c0 lies within TOL.
        if (converged(x, prev, step) || g1 - g0 <= TOL) {
            REAL p, dp;
            bern_eval2(c0, x, p, dp);
            if (abs(p) <= TOL * abs(dp)) {
                status = R_FOUND;
                return clamp(x - p / dp, REAL(0.0), REAL(1.0));
            }
        }
        if (x == prev)
            break; // no progress is possible in this precision
        // A crawl (steps shrinking slowly: a near miss, a multiple root)
        // is left to Bezier subdivision, d knots at a time.
        REAL ratio = step != 0.0 ? abs((x - prev) / step) : REAL(0.0);
        slow = ratio > 0.4 && abs(x - prev) > 8.0 * TOL ? slow + 1 : 0;
        if (prev >= 0.0 && slow >= KNOT_CRAWL)
            break;
        step = prev >= 0.0 ? x - prev : 0.0;
        prev = x;
        knot_insert(c, u, x);
    }
    // out of steps: nothing below u[KA] (or a) is a root
    lo = fresh ? a : max(a, u[KA]);
    status = R_UNCERTAIN;
    return x;
}
#define ROOT_CORE root_knot
#else
#define ROOT_CORE root_bezier
#endif

// The (m-1)-th derivative of c (elevated back to degree DEG), restricted
// to [lo, hi] clamped to [0, 1]; false if that interval is empty.
bool derivative_piece(REAL c[N], int m, inout REAL lo, inout REAL hi,
                      out REAL w[N])
{
    REAL dc[N] = c, t[N];
    w = c;
    for (int r = 1; r < DEG; r++) {
        if (r >= m)
            break;
        // differences (degree DEG-1), then elevated back to degree DEG
        for (int i = 0; i < DEG; i++)
            t[i] = dc[i + 1] - dc[i];
        dc[0] = t[0];
        for (int i = 1; i < DEG; i++)
            dc[i] = (REAL(i) * t[i - 1] + REAL(DEG - i) * t[i]) / REAL(DEG);
        dc[DEG] = t[DEG - 1];
    }
    lo = max(lo, REAL(0.0));
    hi = min(hi, REAL(1.0));
    if (!(hi > lo))
        return false;
    bern_restrict(dc, lo, hi, w);
    return true;
}

// c vanishes at x to within k times its evaluation error.
bool vanishes(REAL c[N], REAL x, REAL k)
{
    REAL ac[N];
    for (int i = 0; i < N; i++)
        ac[i] = abs(c[i]);
    return abs(bern_eval(c, x)) <= k * REAL(DEG) * EPS * bern_eval(ac, x);
}

// One search: the method's own, except that the derivative near a
// multiple root is always solved by Bezier subdivision, which also
// finishes a knot insertion that crawls or ran out of steps (with the
// multiplicity check when the caller asks for it).
REAL root_search(REAL p[N], bool derivative, bool mult, out int status,
                 out REAL lo, out REAL hi, out int m, inout int iters)
{
#if ROOT_METHOD == AS_ROOT_KNOT
    REAL r0 = 0.0;
    if (!derivative) {
        REAL t = root_knot(p, status, lo, hi, m, iters);
        if (status != R_UNCERTAIN || !(lo < 1.0))
            return t;
        // Single insertions crawl or ran out of steps (a near miss, a
        // cluster of roots, a polygon that oscillates long): Bezier
        // subdivision, d insertions at a time, finishes the search right
        // of the point ruled out so far.
        r0 = max(lo, REAL(0.0));
        bern_right(p, r0);
    }
    REAL t = root_bezier(p, mult, status, lo, hi, m, iters);
    lo = r0 + lo * (1.0 - r0);
    hi = r0 + hi * (1.0 - r0);
    return status == R_NONE ? t : r0 + t * (1.0 - r0);
#else
    return ROOT_CORE(p, mult, status, lo, hi, m, iters);
#endif
}

// Smallest root in [0,1], or -1. iters: iterations used (all attempts).
// Up to three searches: with the multiplicity check; where that suspects
// a root of multiplicity m, the root of the (m-1)-th derivative there,
// accepted if c vanishes at it; failing that, the plain iteration. They
// run from one loop so that each search and check is compiled once (every
// call is inlined: three call sites cost three copies of the code). The
// plain iteration starts at r0, the derivative's root where c did not
// vanish (the bottom of a dip), else the left end of the suspected
// cluster, whichever c has no sign change left of (no root there): most
// suspicions come from rays that pass close to the surface and miss it,
// and searching their whole [0, 1] again cost knot insertion most of its
// iterations (docs/DESIGN.md, "Root finder").
REAL root_first(REAL c[N], out int iters, out bool uncertain)
{
    int status, m;
    REAL lo, hi, x = -1.0, plo = 0.0, phi = 1.0, r0 = 0.0;
    REAL p[N] = c;
    iters = 0;
    uncertain = false;
    for (int attempt = 0; attempt < 3; attempt++) {
        for (int j = 0; attempt == 2 && j < 2 && r0 == 0.0; j++) {
            REAL s = j == 0 ? x : plo, l[N] = c;
            if (!(s > 0.0 && s < 1.0))
                continue;
            bern_left(l, s);
            iters++;
            if (!has_sign_change(l)) {
                r0 = s;
                p = c;
                bern_right(p, r0);
            }
        }
        REAL t = root_search(p, attempt == 1, attempt == 0, status, lo, hi,
                             m, iters);
        REAL k = 64.0; // a search out of steps: x only if c vanishes there
        if (attempt == 1) {
            if (status != R_FOUND) {
                p = c; // the plain iteration next
                continue;
            }
            x = plo + t * (phi - plo);
            k = 8.0;
        } else {
            x = t < 0.0 ? t : r0 + t * (1.0 - r0);
            if (attempt == 0 && status == R_MULTIPLE) {
                plo = lo;
                phi = hi;
                if (!derivative_piece(c, m, plo, phi, p)) {
                    p = c;
                    attempt = 1; // straight to the plain iteration
                }
                continue;
            }
            if (status == R_NONE)
                return -1.0;
            if (status != R_UNCERTAIN)
                return x;
        }
        if (vanishes(c, x, k))
            return x;
        if (attempt != 1) {
            uncertain = true;
            return -1.0;
        }
        p = c;
    }
    return x;
}

// Preconditioning (docs/DESIGN.md, "Root finder"): Newton's iteration
// from x, the neighbouring rays' interpolated first root; the root it
// reaches within
// PRE_NEWTON steps (a step below TOL, as knot insertion accepts its
// iterates), or -1 (it left [0, 1], or crawled: a multiple root, a
// tangency).
REAL newton_from(REAL c[N], REAL x, inout int iters)
{
    for (int k = 0; k < PRE_NEWTON; k++) {
        REAL f, df;
        bern_eval2(c, x, f, df);
        iters++;
        REAL s = f / df;
        x -= s;
        if (!(x >= 0.0 && x <= 1.0))
            return -1.0;
        if (abs(s) <= TOL)
            return x;
    }
    return -1.0;
}

// The first root of c, starting from h = [x, x], the neighbouring rays'
// interpolated first root from the coarse pass in c's coordinates (h.x >
// h.y: none). Newton from x proposes r; splitting at q = r - 4 TOL (d knots
// inserted at q, which never changes the polynomial) proves it the first
// root when c has no sign change on [0, q]. Otherwise the root finder
// searches [0, q], and r stands if that holds no root. So the first root
// is never skipped. One call site of root_first (each call is inlined).
REAL root_near(REAL c[N], vec2 h, out int iters, out bool uncertain)
{
    REAL piece[N] = c, r = -1.0, q = 1.0;
    iters = 0;
    uncertain = false;
    if (h.x <= h.y && h.x >= 0.0 && h.x <= 1.0)
        r = newton_from(c, REAL(h.x), iters);
    if (r >= 0.0) {
        q = r - 4.0 * TOL;
        if (q <= 0.0)
            return r;
        bern_left(piece, q);
        iters++;
        if (!has_sign_change(piece))
            return r;
    }
    int it;
    REAL t = root_first(piece, it, uncertain);
    iters += it;
    if (t >= 0.0)
        return r >= 0.0 ? q * t : t;
    return uncertain ? -1.0 : r;
}
