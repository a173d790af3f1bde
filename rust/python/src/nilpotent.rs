//! `rempc._core.NilpotentFeedback` and the two feedback designs (deadbeat, LP-optimal).

use nalgebra::DMatrix;
use numpy::PyArray3;
use pyo3::prelude::*;

use rempc_core::nilpotent::{self, NilpotentFeedback};

use crate::convert::{
    count_arg, matrices_arg, matrices_out, matrix_arg, matrix_out, opt_vector_arg, polytope_arg,
    set_arg, Arr2, Arr3,
};
use crate::errors::core;

/// A nilpotent disturbance feedback: ``L_0 = I``, ``L_{j+1} = A L_j + B M_j`` and
/// ``L_{N_np} = 0`` (checked to working precision). ``M_j = K_j L_j`` is the correction
/// applied to the inputs ``j`` steps after a disturbance. Usually built by
/// ``rempc.nilpotent_feedback``.
///
/// Parameters
/// ----------
/// A : array_like, shape (n, n)
/// B : array_like, shape (n, m)
/// L : array_like, shape (N_np + 1, n, n)
/// M : array_like, shape (N_np, m, n)
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     The recursion or ``L_{N_np} = 0`` does not hold.
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> F = rempc.NilpotentFeedback([[2.0]], [[1.0]], np.array([[[1.0]], [[0.0]]]), np.array([[[-2.0]]]))
/// >>> F.N_np, F.M
/// (1, array([[[-2.]]]))
#[pyclass(frozen, module = "rempc._core", name = "NilpotentFeedback")]
pub struct PyNilpotentFeedback {
    pub(crate) inner: NilpotentFeedback,
    /// The system it was designed for (kept so that pickling goes through the constructor).
    a: DMatrix<f64>,
    b: DMatrix<f64>,
}

#[pymethods]
impl PyNilpotentFeedback {
    #[new]
    #[allow(non_snake_case)]
    fn new_py(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        L: &Bound<'_, PyAny>,
        M: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let a = matrix_arg(A, "A", "(n, n)")?;
        let b = matrix_arg(B, "B", "(n, m)")?;
        let l = matrices_arg(L, "L", "(N_np + 1, n, n)")?;
        let m = matrices_arg(M, "M", "(N_np, m, n)")?;
        Ok(PyNilpotentFeedback {
            inner: core(NilpotentFeedback::new(&a, &b, l, m))?,
            a,
            b,
        })
    }

    /// Pickling through the constructor: ``NilpotentFeedback(A, B, L, M)``.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (Arr2<'py>, Arr2<'py>, Arr3<'py>, Arr3<'py>),
    )> {
        let py = slf.py();
        let me = slf.get();
        Ok((
            slf.get_type().into_any(),
            (
                matrix_out(py, &me.a),
                matrix_out(py, &me.b),
                me.l_mats(py),
                me.m_mats(py),
            ),
        ))
    }

    /// ``L_0 ... L_{N_np}``, shape (N_np + 1, n, n); ``L[N_np]`` is zero.
    #[getter(L)]
    fn l_mats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let l = &self.inner.l;
        let (r, c) = l.first().map_or((0, 0), |m| m.shape());
        matrices_out(py, l, r, c)
    }

    /// ``M_0 ... M_{N_np - 1}``, shape (N_np, m, n).
    #[getter(M)]
    fn m_mats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let m = &self.inner.m;
        let n = self.inner.l.first().map_or(0, |l| l.nrows());
        let (r, c) = m.first().map_or((0, n), |m| m.shape());
        matrices_out(py, m, r, c)
    }

    /// Number of steps N_np after which a disturbance has no effect.
    #[getter(N_np)]
    fn n_np(&self) -> usize {
        self.inner.steps()
    }

    fn __repr__(&self) -> String {
        format!("NilpotentFeedback(N_np={})", self.inner.steps())
    }
}

/// A constant gain K with ``A + B K`` nilpotent (pole placement at 0), as a
/// NilpotentFeedback. Prefer ``rempc.nilpotent_feedback(A, B, "deadbeat")``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     ``(A, B)`` is not controllable.
#[pyfunction]
#[allow(non_snake_case)]
fn deadbeat_feedback(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
) -> PyResult<PyNilpotentFeedback> {
    let a = matrix_arg(A, "A", "(n, n)")?;
    let b = matrix_arg(B, "B", &format!("({}, m)", a.nrows()))?;
    Ok(PyNilpotentFeedback {
        inner: core(py.detach(|| nilpotent::deadbeat(&a, &b)))?,
        a,
        b,
    })
}

/// The LP-optimal nilpotent feedback of length ``N_np`` (least weighted total tightening of
/// ``Y`` by ``W``). Prefer ``rempc.nilpotent_feedback(A, B, "optimal", ...)``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     No nilpotent feedback of length ``N_np`` exists.
/// SolverError
///     The LP solver failed.
#[pyfunction]
// the Python signature (the paper's names and order), one Rust argument each
#[allow(non_snake_case, clippy::too_many_arguments)]
#[pyo3(signature = (A, B, C, D, Y, W, N_np, weights = None))]
fn optimal_feedback(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
    C: &Bound<'_, PyAny>,
    D: &Bound<'_, PyAny>,
    Y: &Bound<'_, PyAny>,
    W: &Bound<'_, PyAny>,
    N_np: &Bound<'_, PyAny>,
    weights: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyNilpotentFeedback> {
    let n_np = count_arg(N_np, "N_np")?;
    let a = matrix_arg(A, "A", "(n, n)")?;
    let n = a.nrows();
    let b = matrix_arg(B, "B", &format!("({n}, m)"))?;
    let c = matrix_arg(C, "C", &format!("(l, {n})"))?;
    let d = matrix_arg(D, "D", &format!("({}, {})", c.nrows(), b.ncols()))?;
    let y = polytope_arg(Y, "Y")?;
    let w = set_arg(W, "W")?;
    let wts = opt_vector_arg(weights, "weights", &format!("({},)", y.n_facets()))?;
    let f = core(py.detach(|| nilpotent::optimal(&a, &b, &c, &d, y, w, n_np, wts.as_ref())))?;
    Ok(PyNilpotentFeedback { inner: f, a, b })
}

/// Add the feedback class and designs to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyNilpotentFeedback>()?;
    m.add_function(wrap_pyfunction!(deadbeat_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(optimal_feedback, m)?)?;
    Ok(())
}
