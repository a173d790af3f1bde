//! `rempc._core.Tightening` and `tighten`: whole-horizon constraint tightening.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use rempc_core::sets::Polytope;
use rempc_core::tightening::{tighten as core_tighten, Tightening};

use crate::convert::{
    count_arg, describe, matrix_arg, matrix_out, real_arg, set_arg, vector_arg, vector_out, Arr1,
    Arr2,
};
use crate::errors::{core, ArgumentTypeError, DimensionError, InvalidArgumentError};
use crate::nilpotent::PyNilpotentFeedback;
use crate::polytope::PyPolytope;

/// The tightened output sets ``Y_0 ... Y_N`` and ``Y^s`` (same normals as ``Y``).
///
/// Returned by ``rempc.tighten``.
#[pyclass(frozen, module = "rempc._core", name = "Tightening")]
pub struct PyTightening {
    inner: Tightening,
    y: Py<PyPolytope>,
}

#[pymethods]
impl PyTightening {
    /// A tightening from its data (what pickling stores): ``Y`` and the offsets of
    /// ``Y_0 … Y_N`` (shape (N + 1, n_facets), row 0 equal to ``Y.h``) and of ``Y^s``.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Shapes that do not match ``Y``, or non-finite offsets.
    /// InvalidArgumentError
    ///     Row 0 of ``offsets`` is not ``Y.h``.
    #[new]
    #[allow(non_snake_case)]
    fn new_py(
        Y: &Bound<'_, PyAny>,
        offsets: &Bound<'_, PyAny>,
        steady: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let yb = Y.cast::<PyPolytope>().map_err(|_| {
            ArgumentTypeError::new_err(format!("Y: expected a rempc.Polytope, got {}", describe(Y)))
        })?;
        let y = &yb.get().inner;
        let m = y.n_facets();
        let off = matrix_arg(offsets, "offsets", &format!("(N + 1, {m})"))?;
        let st = vector_arg(steady, "steady", &format!("({m},)"))?;
        if off.ncols() != m || off.nrows() == 0 {
            return Err(DimensionError::new_err(format!(
                "offsets: expected (N + 1, {m}), got ({}, {})",
                off.nrows(),
                off.ncols()
            )));
        }
        if st.len() != m {
            return Err(DimensionError::new_err(format!(
                "steady: expected ({m},), got ({},)",
                st.len()
            )));
        }
        if off.row(0).transpose() != *y.offsets() {
            return Err(InvalidArgumentError::new_err(
                "offsets: row 0 must equal Y.h (the untightened set)",
            ));
        }
        Ok(PyTightening {
            inner: Tightening {
                offsets: off,
                steady: st,
            },
            y: yb.clone().unbind(),
        })
    }

    /// Pickling through the constructor: ``Tightening(Y, offsets, steady)``.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Py<PyPolytope>, Arr2<'py>, Arr1<'py>))> {
        let py = slf.py();
        let me = slf.get();
        Ok((
            slf.get_type().into_any(),
            (me.y.clone_ref(py), me.offsets(py), me.steady(py)),
        ))
    }

    /// Offsets of ``Y_0 ... Y_N``, shape (N + 1, n_facets); row 0 is ``Y.h``.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.offsets)
    }

    /// Offsets of the steady-state set ``Y^s = Y_N ⊖ B_eps``, shape (n_facets,).
    #[getter]
    fn steady<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.steady)
    }

    /// The horizon N (number of tightening steps).
    #[getter(N)]
    fn horizon(&self) -> usize {
        self.inner.offsets.nrows().saturating_sub(1)
    }

    /// The untightened set ``Y``.
    #[getter(Y)]
    fn y_set(&self, py: Python<'_>) -> Py<PyPolytope> {
        self.y.clone_ref(py)
    }

    /// ``Y_j`` as a Polytope, ``0 <= j <= N``.
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     ``j > N``.
    fn stage(&self, py: Python<'_>, j: &Bound<'_, PyAny>) -> PyResult<PyPolytope> {
        let j = count_arg(j, "j")?;
        let y = self.y.bind(py).get();
        Ok(PyPolytope::wrap(core(self.inner.stage(&y.inner, j))?))
    }

    /// ``Y^s`` as a Polytope.
    fn steady_set(&self, py: Python<'_>) -> PyResult<PyPolytope> {
        let y = self.y.bind(py).get();
        Ok(PyPolytope::wrap(core(Polytope::new(
            y.inner.normals().clone(),
            self.inner.steady.clone(),
        ))?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Tightening(N={}, n_facets={})",
            self.horizon(),
            self.inner.steady.len()
        )
    }
}

/// Whole-horizon constraint tightening (paper eq. 4–5), in one call:
/// ``Y_0 = Y``, ``Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W`` for ``j < N``, and
/// ``Y^s = Y_N ⊖ B_eps`` (the inf-ball: offsets shrink by ``eps ||H_i||_1``).
///
/// Parameters
/// ----------
/// Y : Polytope
///     Output constraint set in R^l.
/// W : Polytope or Zonotope
///     Disturbance set on the state space R^n.
/// C : array_like, shape (l, n)
/// D : array_like, shape (l, m)
/// feedback : NilpotentFeedback
/// N : int
///     Horizon.
/// eps : float, optional
///     Radius of the steady-state margin (default, and ``None``: 0).
///
/// Returns
/// -------
/// Tightening
///     ``.offsets`` (N + 1, n_facets), ``.steady``, ``.stage(j)``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// EmptySetError
///     A tightened set is empty: ``.stage``, ``.facet`` and ``.certificate`` say where and
///     why (Farkas multipliers).
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
/// >>> F = rempc.nilpotent_feedback(A, B, "deadbeat")
/// >>> Y = rempc.Polytope.box([-5.0, -5.0, -2.0], [5.0, 5.0, 2.0])
/// >>> C, D = np.vstack([np.eye(2), np.zeros((1, 2))]), np.array([[0.0], [0.0], [1.0]])
/// >>> W = rempc.Zonotope.box([-0.1, -0.1], [0.1, 0.1])
/// >>> T = rempc.tighten(Y, W, C, D, F, N=4)
/// >>> T.offsets.shape, bool(np.all(np.diff(T.offsets, axis=0) <= 0))
/// ((5, 6), True)
#[pyfunction]
// the Python signature (the paper's names and order), one Rust argument each
#[allow(non_snake_case, clippy::too_many_arguments)]
#[pyo3(name = "tighten", signature = (Y, W, C, D, feedback, N, eps = None))]
fn tighten_py<'py>(
    py: Python<'py>,
    Y: &Bound<'py, PyAny>,
    W: &Bound<'py, PyAny>,
    C: &Bound<'py, PyAny>,
    D: &Bound<'py, PyAny>,
    feedback: &Bound<'py, PyAny>,
    N: &Bound<'py, PyAny>,
    eps: Option<&Bound<'py, PyAny>>,
) -> PyResult<PyTightening> {
    let n_steps = count_arg(N, "N")?;
    let eps = eps.map_or(Ok(0.0), |e| real_arg(e, "eps"))?;
    let yb = Y.cast::<PyPolytope>().map_err(|_| {
        ArgumentTypeError::new_err(format!("Y: expected a rempc.Polytope, got {}", describe(Y)))
    })?;
    let w = set_arg(W, "W")?;
    let f = feedback.cast::<PyNilpotentFeedback>().map_err(|_| {
        ArgumentTypeError::new_err(format!(
            "feedback: expected a rempc.NilpotentFeedback, got {}",
            describe(feedback)
        ))
    })?;
    let c = matrix_arg(C, "C", "(l, n)")?;
    let d = matrix_arg(D, "D", "(l, m)")?;
    let y = &yb.get().inner;
    let fb = &f.get().inner;
    let t = core(py.detach(|| core_tighten(y, w, &c, &d, fb, n_steps, eps)))?;
    Ok(PyTightening {
        inner: t,
        y: yb.clone().unbind(),
    })
}

/// Add the tightening class and function to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTightening>()?;
    m.add_function(wrap_pyfunction!(tighten_py, m)?)?;
    Ok(())
}
