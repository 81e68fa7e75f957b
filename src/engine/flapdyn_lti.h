/*
 * flapdyn_lti.h -- frequency-domain and structural analysis of LTI models
 *     dx/dt = A x + B u,  y = C x + D u
 * (A n x n, B n x m, C p x n, D p x m; all row-major; D may be NULL for 0).
 *
 *  - frequency response G(jw) = C (jw I - A)^-1 B + D by the Hessenberg
 *    method (Laub, IEEE TAC 26:407, 1981): A = Q H Q' once (dgehrd/dorghr),
 *    then per frequency one O(n^2 m) solve of the Hessenberg system
 *    (jw I - H) X = Q' B by Gaussian elimination with adjacent-row pivoting;
 *  - singular values of G(jw) (zgesvd);
 *  - invariant (transmission) zeros of any system: the Rosenbrock pencil
 *    ([A B; C D], [I 0; 0 0]) reduced to a square regular pencil (Emami-Naeini
 *    & Van Dooren 1982, SLICOT AB08ND), then dggev;
 *  - minimal realisation by the orthogonal controllability staircase (Van
 *    Dooren 1981; SLICOT TB01PD) applied to (A, B) and then to (A', C');
 *  - gain/phase/delay margins of a SISO loop with an exact delay e^{-s tau}.
 */
#ifndef FLAPDYN_LTI_H
#define FLAPDYN_LTI_H

#include <stddef.h>

#include "flapdyn_err.h"

/* G(j w[k]) for k < nw into Gre, Gim (nw*p*m each, G[k][i][j] at
   (k*p + i)*m + j).  w may be 0 (DC).  FLAPDYN_ESING names the frequency
   at which jw I - A is singular (a pole on the imaginary axis). */
int flapdyn_lti_freqresp(size_t n, size_t m, size_t p, const double *A, const double *B,
                         const double *C, const double *D, size_t nw, const double *w,
                         double *Gre, double *Gim, flapdyn_err *err);

/* Singular values of G(j w[k]), descending, into sv (nw*min(p,m)). */
int flapdyn_lti_sigma(size_t n, size_t m, size_t p, const double *A, const double *B,
                      const double *C, const double *D, size_t nw, const double *w, double *sv,
                      flapdyn_err *err);

/* Invariant (transmission) zeros of any system (p and m independent) into
   zre, zim (room for n); *nz is the number of finite zeros and *rank (may
   be NULL) the normal rank of G(s), found by the reduction of Emami-Naeini
   & Van Dooren (1982; SLICOT AB08ND): orthogonal row and column
   compressions (SVD rank decisions above (n + p)(n + m) eps ||S||_F of the
   state-balanced system matrix S = [A B; C D]) to a square pencil of full
   normal rank whose generalized eigenvalues (dggev) are the zeros.
   FLAPDYN_ESING if the normal rank is below min(p, m) (a degenerate
   system: every s is a zero; *rank is set). */
int flapdyn_lti_zeros(size_t n, size_t m, size_t p, const double *A, const double *B,
                      const double *C, const double *D, double *zre, double *zim, size_t *nz,
                      size_t *rank, flapdyn_err *err);

/* Minimal realisation: on return A (r x r, leading block of the n x n
   array, row stride r), B (r x m, row stride m), C (p x r, row stride r) in
   place, *r the order kept.  The states are first balanced (diagonal
   scaling by powers of 2, as SLICOT TB01ID); in the staircase of (A, B)
   the rank of the B block counts the singular values above tol ||B||_F and
   that of each A block those above tol ||A||_F (balanced), in the dual
   staircase of the controllable part C and A likewise (tol <= 0:
   sqrt(eps)): the order does not depend on the units of states, inputs,
   outputs or time. */
int flapdyn_lti_minreal(size_t n, size_t m, size_t p, double *A, double *B, double *C,
                        double tol, size_t *r, flapdyn_err *err);

/* Margins of the negative-feedback loop u = -y around the SISO system
   (A, b, c, d) with the loop delay tau >= 0: L(jw) = G(jw) e^{-jw tau}. */
typedef struct flapdyn_margin {
  double gm;     /* gain margin 1/|L(j wpc)| at the phase crossover whose margin is nearest
                    0 dB (INFINITY if none) */
  double wpc;    /* phase crossover frequency, rad/s (NAN if none) */
  double pm;     /* phase margin, rad: pi + arg L(j wgc) in (-pi, pi] at the gain crossover
                    of smallest |margin| (NAN if |L| never crosses 1) */
  double wgc;    /* gain crossover frequency, rad/s (NAN if none) */
  double dm;     /* delay margin, s: min over gain crossovers of pm_k / wgc_k (pm_k taken
                    in [0, 2 pi)); INFINITY if no crossover */
  double wdm;    /* the crossover giving dm */
} flapdyn_margin;

/* Crossovers are located on a log grid of npts points in [wmin, wmax],
   merged with points around each pole and zero -sigma + i w0 of the loop
   (w0 inside the range, poles up to FLAPDYN_EIG_MAXN states): steps of
   sigma/8 within 4 sigma of w0, then offsets 1.2 apart out to where the
   log grid's step is finer (L varies on the scale sigma there, and a
   lightly damped pair's crossovers can fall in one log cell), and refined
   by bisection to 1e-12 relative. */
int flapdyn_lti_margin(size_t n, const double *A, const double *b, const double *c, double d,
                       double tau, double wmin, double wmax, size_t npts, flapdyn_margin *out,
                       flapdyn_err *err);

#endif
