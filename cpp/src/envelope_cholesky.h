// Private: Cholesky factorisation of symmetric positive definite matrices kept
// inside their envelope (profile), for the dense solvers of the core.
//
// A matrix is stored row-major, n x n, lower triangle only. Row i's envelope
// starts at env[i] <= i: entries left of it are zero in the matrix and, in the
// Crout order used here, stay zero in its factor L, so they are neither read
// nor written. With unknowns ordered children before parents (a limb's DOF
// before the trunk's, the camera last), a limb couples only with itself and
// what comes after it and most of the lower triangle lies outside the envelope.
#pragma once

namespace motionrecon::internal {

// The first nonzero column of each row of the lower triangle of the n x n
// row-major `a` (i where the row is zero left of its diagonal): the smallest
// envelope that holds a.
void FindEnvelope(const double* a, int n, int* env);

// In-place A = L L^T of the lower triangle within `env`; false if A is not
// numerically positive definite.
bool EnvelopeCholesky(double* a, int n, const int* env);

// The factorisation of the first k unknowns only (k <= n): rows and columns
// 0..k-1 become L11 (A11 = L11 L11^T), rows k.. of columns 0..k-1 become
// W^T = A21 L11^-T, and the trailing block A22 becomes the Schur complement
// A22 - A21 A11^-1 A12 = A22 - W^T W (still its lower triangle only). False
// if A11 is not numerically positive definite.
bool PartialEnvelopeCholesky(double* a, int n, int k, const int* env);

// b <- L^-1 b and b <- L^-T b for the k x k factor L in the top left of the
// row-major factor `l` with row stride `stride` (n of the factorisation).
void EnvelopeForward(const double* l, int stride, int k, const int* env, double* b);
void EnvelopeBackward(const double* l, int stride, int k, const int* env, double* b);

// y = A x for the symmetric n x n A stored as its lower triangle within `env`.
void EnvelopeSymmetricProduct(const double* a, int n, const int* env, const double* x, double* y);

// Row i of a factor times b, over its columns env[i] .. k - 1 (W^T b for the rows past k
// of a partial factorisation).
double EnvelopeRowDot(const double* l, int stride, int i, int k, const int* env, const double* b);
// b[env[i] .. k - 1] -= s * row i of the factor over those columns (b -= s W e_i).
void EnvelopeRowAxpy(const double* l, int stride, int i, int k, const int* env, double s, double* b);

}  // namespace motionrecon::internal
