//! Which entries of the model are free, and the packing of the parameter vector theta.

use nalgebra::{DMatrix, DVector, RowDVector};

/// The model structure: sizes, names, and the free entries.
///
/// theta = [free A entries (row-major), free B entries (row-major), then for each maneuver:
/// its free bias rows, then its initial state x0 (all states) when `estimate_x0`].
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    /// State names (also the output names: the outputs are the states).
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Free entries (row, column) of A.
    pub free_a: Vec<(usize, usize)>,
    /// Free entries (row, column) of B.
    pub free_b: Vec<(usize, usize)>,
    /// Rows whose bias is estimated, per maneuver.
    pub free_bias: Vec<usize>,
    /// Whether each maneuver's initial state is estimated.
    pub estimate_x0: bool,
    /// Outputs beyond the states (accelerometers), each a row of the state equation.
    pub extra_outputs: Vec<ExtraOutput>,
    /// States without a measurement (a sideslip with no vane): their output columns carry no
    /// weight in the fit (R^-1 = 0), and the state is seen only through the other outputs.
    pub unmeasured: Vec<usize>,
}

/// An output that measures one row of the state equation plus known kinematic terms:
/// y = (A[row,:] + c_offset) x + B[row,:] u + bias[row]; or, with no row, a fixed linear
/// combination of the states, y = c_offset x.
///
/// Specific force is the first kind: a_x = u_dot + w q + g cos(theta) theta (linearised), so
/// with `row` = u and `c_offset` = [0, 0, w_trim, g cos(theta_trim)] it shares the X-row
/// parameters and sharpens them (the accelerometer is far less noisy than the pitot). The
/// airspeed of an aircraft without an alpha vane is the second: dV = (u0 du + v0 dv +
/// w0 dw) / V0, that is cos(alpha0) cos(beta0) du + sin(beta0) dv + sin(alpha0) cos(beta0)
/// dw.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtraOutput {
    /// Output name (a flight-log column, e.g. `accel_x_mps2`).
    pub name: String,
    /// The state-equation row it measures, if any.
    pub row: Option<usize>,
    /// Known terms added to A's row (the whole output matrix row without one).
    pub c_offset: DVector<f64>,
}

impl ExtraOutput {
    /// Its output-matrix row C: A[row,:] + c_offset, or c_offset.
    pub fn c_row(&self, a: &DMatrix<f64>) -> DVector<f64> {
        match self.row {
            Some(i) => a.row(i).transpose() + &self.c_offset,
            None => self.c_offset.clone(),
        }
    }

    /// Its feedthrough row D: B[row,:], or zero.
    pub fn d_row(&self, b: &DMatrix<f64>) -> DVector<f64> {
        match self.row {
            Some(i) => b.row(i).transpose(),
            None => DVector::zeros(b.ncols()),
        }
    }

    /// Its share of a maneuver's bias: bias[row], or 0.
    pub fn bias(&self, bias: &DVector<f64>) -> f64 {
        self.row.map_or(0.0, |i| bias[i])
    }

    /// Its rows C and D, as rows to meet a sample's state and input rows, and its share of
    /// the maneuver's `bias`: the output at sample t is `x_t . C + u_t . D + bias`.
    pub fn output_rows(
        &self,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        bias: &DVector<f64>,
    ) -> (RowDVector<f64>, RowDVector<f64>, f64) {
        (
            self.c_row(a).transpose(),
            self.d_row(b).transpose(),
            self.bias(bias),
        )
    }

    /// Whether it measures state-equation row `i` (and so depends on that row's
    /// parameters directly).
    pub fn measures_row(&self, i: usize) -> bool {
        self.row == Some(i)
    }
}

/// Model parameters: shared A and B, per-maneuver bias and initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameters {
    /// State matrix A.
    pub a: DMatrix<f64>,
    /// Input matrix B.
    pub b: DMatrix<f64>,
    /// Bias of x_dot, one per maneuver.
    pub bias: Vec<DVector<f64>>,
    /// Initial state, one per maneuver.
    pub x0: Vec<DVector<f64>>,
}

impl Structure {
    /// Number of states n.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// Number of outputs: the states, then the extra outputs.
    pub fn n_out(&self) -> usize {
        self.n() + self.extra_outputs.len()
    }

    /// Whether output `i` is measured (every extra output is; a state unless listed in
    /// [`Structure::unmeasured`]).
    pub fn is_measured(&self, i: usize) -> bool {
        !self.unmeasured.contains(&i)
    }

    /// Number of inputs m.
    pub fn m(&self) -> usize {
        self.inputs.len()
    }

    /// Number of shared (A, B) parameters.
    pub fn n_shared(&self) -> usize {
        self.free_a.len() + self.free_b.len()
    }

    /// Number of parameters of one maneuver.
    pub fn n_per_maneuver(&self) -> usize {
        self.free_bias.len() + if self.estimate_x0 { self.n() } else { 0 }
    }

    /// Length of theta for `n_maneuvers`.
    pub fn n_theta(&self, n_maneuvers: usize) -> usize {
        self.n_shared() + n_maneuvers * self.n_per_maneuver()
    }

    /// Offset of maneuver `k`'s parameters in theta.
    pub fn maneuver_offset(&self, k: usize) -> usize {
        self.n_shared() + k * self.n_per_maneuver()
    }

    /// Human-readable names of theta's entries (`A[q_radps,w_mps]`, `bias[2][u_mps]`, ...).
    pub fn names(&self, n_maneuvers: usize) -> Vec<String> {
        let mut names: Vec<String> = self
            .free_a
            .iter()
            .map(|&(i, j)| format!("A[{},{}]", self.states[i], self.states[j]))
            .chain(
                self.free_b
                    .iter()
                    .map(|&(i, j)| format!("B[{},{}]", self.states[i], self.inputs[j])),
            )
            .collect();
        for k in 0..n_maneuvers {
            names.extend(
                self.free_bias
                    .iter()
                    .map(|&i| format!("bias[{k}][{}]", self.states[i])),
            );
            if self.estimate_x0 {
                names.extend(self.states.iter().map(|s| format!("x0[{k}][{s}]")));
            }
        }
        names
    }

    /// theta of `p`.
    pub fn pack(&self, p: &Parameters) -> DVector<f64> {
        let mut theta = Vec::with_capacity(self.n_theta(p.bias.len()));
        theta.extend(self.free_a.iter().map(|&(i, j)| p.a[(i, j)]));
        theta.extend(self.free_b.iter().map(|&(i, j)| p.b[(i, j)]));
        for (bias, x0) in p.bias.iter().zip(&p.x0) {
            theta.extend(self.free_bias.iter().map(|&i| bias[i]));
            if self.estimate_x0 {
                theta.extend(x0.iter().copied());
            }
        }
        DVector::from_vec(theta)
    }

    /// Writes theta into `p` (entries not in theta keep their values).
    pub fn unpack(&self, theta: &DVector<f64>, p: &mut Parameters) {
        let mut k = 0;
        for &(i, j) in &self.free_a {
            p.a[(i, j)] = theta[k];
            k += 1;
        }
        for &(i, j) in &self.free_b {
            p.b[(i, j)] = theta[k];
            k += 1;
        }
        for (bias, x0) in p.bias.iter_mut().zip(p.x0.iter_mut()) {
            for &i in &self.free_bias {
                bias[i] = theta[k];
                k += 1;
            }
            if self.estimate_x0 {
                for v in x0.iter_mut() {
                    *v = theta[k];
                    k += 1;
                }
            }
        }
    }
}
