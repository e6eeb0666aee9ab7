//! Simulation of the discretised model and its output sensitivities dy/dtheta.
#![allow(non_snake_case)]

use crate::discretise::{Discrete, discretise};
use crate::oe::{Maneuver, R_FLOOR};
use crate::{Parameters, Structure};
use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim, Dyn, OVector, U1, U4};
use rayon::prelude::*;

/// Model outputs y (N x n) of maneuver `k` under `p`.
pub fn simulate(p: &Parameters, k: usize, maneuver: &Maneuver) -> DMatrix<f64> {
    let d = discretise(&p.a, &p.b, &p.bias[k], maneuver.dt_s);
    run(&d, &p.x0[k], maneuver)
}

/// Model outputs (N x n_out: the states, then the structure's extra outputs) of maneuver `k`.
pub fn simulate_outputs(
    structure: &Structure,
    p: &Parameters,
    k: usize,
    maneuver: &Maneuver,
) -> DMatrix<f64> {
    let x = simulate(p, k, maneuver);
    if structure.extra_outputs.is_empty() {
        return x;
    }
    let n = structure.n();
    let n_samples = x.nrows();
    let mut y = DMatrix::zeros(n_samples, structure.n_out());
    y.view_mut((0, 0), (n_samples, n)).copy_from(&x);
    for (q, e) in structure.extra_outputs.iter().enumerate() {
        let (c, d, b) = e.output_rows(&p.a, &p.b, &p.bias[k]);
        for t in 0..n_samples {
            y[(t, n + q)] = x.row(t).dot(&c) + maneuver.u_direct.row(t).dot(&d) + b;
        }
    }
    y
}

pub(crate) fn run(d: &Discrete, x0: &DVector<f64>, maneuver: &Maneuver) -> DMatrix<f64> {
    match x0.len() {
        // Four states (every aircraft axis): fixed-size vectors the compiler unrolls.
        4 => run_in(U4, d, x0, maneuver),
        n => run_in(Dyn(n), d, x0, maneuver),
    }
}

/// `x_{k+1} = gamma_b + Phi x_k + Gamma u_k` from `x0`, the states stacked as the rows of the
/// result, in vectors of dimension `dim`. Each state is summed in the same order whatever
/// the dimension (`gamma_b`, then Phi's columns, then Gamma's), so fixed-size and general
/// runs agree to the bit.
fn run_in<D: Dim>(dim: D, d: &Discrete, x0: &DVector<f64>, maneuver: &Maneuver) -> DMatrix<f64>
where
    DefaultAllocator: Allocator<D>,
{
    let n = x0.len();
    let vector = |s: &[f64]| OVector::<f64, D>::from_column_slice_generic(dim, U1, s);
    let phi: Vec<OVector<f64, D>> = d.phi.as_slice().chunks_exact(n).map(vector).collect();
    let gamma: Vec<OVector<f64, D>> = d.gamma.as_slice().chunks_exact(n).map(vector).collect();
    let gamma_bias = vector(d.gamma_bias.as_slice());
    let mut x = vector(x0.as_slice());
    let mut next = gamma_bias.clone();
    let n_samples = maneuver.u.nrows();
    let mut y = DMatrix::zeros(n_samples, n);
    for k in 0..n_samples {
        for (i, x_i) in x.iter().enumerate() {
            y[(k, i)] = *x_i;
        }
        next.copy_from(&gamma_bias);
        for (phi_j, x_j) in phi.iter().zip(x.iter()) {
            next.axpy(*x_j, phi_j, 1.0);
        }
        for (j, gamma_j) in gamma.iter().enumerate() {
            next.axpy(maneuver.u[(k, j)], gamma_j, 1.0);
        }
        std::mem::swap(&mut x, &mut next);
    }
    y
}

/// Discrete sensitivity blocks of one shared parameter: d(Phi), d(Gamma), d(G) where
/// G = int_0^dt e^{A s} ds (so d(gamma_bias) = dG * bias).
pub(crate) struct SensitivityBlocks {
    d_phi: DMatrix<f64>,
    d_gamma: DMatrix<f64>,
    d_g: DMatrix<f64>,
}

/// Exact derivatives of the discretisation with respect to A_ij or B_ij, from the matrix
/// exponential of the sensitivity-augmented system (Van Loan 1978):
///
/// $$ \exp\left(\begin{bmatrix}A & 0 & B & I\\ \partial A & A & \partial B & 0\\ 0&0&0&0\end{bmatrix}\Delta t\right)
///    = \begin{bmatrix}\Phi & 0 & \Gamma & G\\ \partial\Phi & \Phi & \partial\Gamma & \partial G\\ 0&0&I&0\end{bmatrix} $$
pub(crate) fn sensitivity_blocks(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    da: &DMatrix<f64>,
    db: &DMatrix<f64>,
    dt: f64,
) -> SensitivityBlocks {
    let n = a.nrows();
    let m = b.ncols();
    let size = 2 * n + m + n;
    let mut z = DMatrix::zeros(size, size);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, 2 * n), (n, m)).copy_from(b);
    z.view_mut((0, 2 * n + m), (n, n)).fill_with_identity();
    z.view_mut((n, 0), (n, n)).copy_from(da);
    z.view_mut((n, n), (n, n)).copy_from(a);
    z.view_mut((n, 2 * n), (n, m)).copy_from(db);
    let e = (z * dt).exp();
    SensitivityBlocks {
        d_phi: e.view((n, 0), (n, n)).into_owned(),
        d_gamma: e.view((n, 2 * n), (n, m)).into_owned(),
        d_g: e.view((n, 2 * n + m), (n, n)).into_owned(),
    }
}

/// G = int_0^dt e^{A s} ds.
pub(crate) fn integral_of_exp(a: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).fill_with_identity();
    (z * dt).exp().view((0, n), (n, n)).into_owned()
}

/// M and the gradient for the current parameters.
pub(crate) struct Evaluation {
    pub(crate) information: DMatrix<f64>,
    pub(crate) gradient: DVector<f64>,
    /// The gradient's share from each output, column i = R_ii^-1 sum_t S_i(t)' v_i(t): the
    /// columns sum to `gradient`, and they give the curvature that the re-estimation of R
    /// adds to the maximum-likelihood cost ([`crate::oe`]).
    pub(crate) output_gradients: DMatrix<f64>,
    /// Each maneuver's weighted sensitivities and residuals, kept so that the
    /// coloured-residual standard errors at these parameters need no second pass.
    pub(crate) passes: Vec<WeightedPass>,
}

/// One maneuver's sensitivity pass, weighted by R^-1/2: column `t n + i` of `rows_t` is
/// R_ii^-1/2 dy_i(t)/dtheta over the maneuver's local parameters
/// ([`Propagator::local`]), and `residual[t n + i]` = R_ii^-1/2 v_i(t).
pub(crate) struct WeightedPass {
    pub(crate) rows_t: DMatrix<f64>,
    pub(crate) residual: DVector<f64>,
    /// Per output, the residual's autocovariance ([`crate::crb::residual_autocovariance`]),
    /// formed when first asked for.
    autocovariance: std::sync::OnceLock<Vec<Vec<f64>>>,
}

impl WeightedPass {
    pub(crate) fn new(rows_t: DMatrix<f64>, residual: DVector<f64>) -> Self {
        Self {
            rows_t,
            residual,
            autocovariance: std::sync::OnceLock::new(),
        }
    }

    /// Per output (of `n`), the autocovariance of the residual within the maneuver.
    pub(crate) fn autocovariance(&self, n: usize) -> &[Vec<f64>] {
        self.autocovariance.get_or_init(|| {
            let len = self.residual.len() / n;
            (0..n)
                .map(|i| {
                    let res: Vec<f64> = (0..len).map(|t| self.residual[t * n + i]).collect();
                    crate::crb::residual_autocovariance(&res)
                })
                .collect()
        })
    }
}

/// The cost J under `r`, and the residual sum of squares per output (from which R is
/// re-estimated without simulating again).
pub(crate) fn cost(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
    r: &DVector<f64>,
) -> Result<(f64, DVector<f64>), String> {
    let mut j = 0.0;
    let mut rss = DVector::zeros(structure.n_out());
    for (k, m) in maneuvers.iter().enumerate() {
        let y = simulate_outputs(structure, p, k, m);
        let v = &m.z - &y;
        for (i, ((col, rr), acc)) in v
            .column_iter()
            .zip(r.iter())
            .zip(rss.iter_mut())
            .enumerate()
        {
            if !structure.is_measured(i) {
                continue;
            }
            let sq = col.norm_squared();
            j += 0.5 * sq / rr;
            *acc += sq;
        }
    }
    if j.is_finite() {
        Ok((j, rss))
    } else {
        Err(format!("cost {j}"))
    }
}

/// Fixed-size copies of the sensitivity recursion for four states and up to two inputs.
pub(crate) struct Fast4 {
    /// Count of free A entries (the shared parameters before the B entries).
    n_a: usize,
    phi: nalgebra::Matrix4<f64>,
    d_phi: Vec<nalgebra::Matrix4<f64>>,
    d_gamma: Vec<nalgebra::Matrix4x2<f64>>,
    constant: Vec<nalgebra::Vector4<f64>>,
}

/// How a parameter enters an extra output directly (see [`Propagator::run`]).
#[derive(Clone, Copy)]
enum Direct {
    None,
    State(usize),
    Input(usize),
    Unit,
}

/// The discretisation and its sensitivity blocks for one parameter set.
pub(crate) struct Propagator {
    d0: Discrete,
    g_int: DMatrix<f64>,
    blocks: Vec<SensitivityBlocks>,
    /// [dPhi_c dGamma_c] of every shared parameter c stacked row-wise, (n n_shared) x
    /// (n + m), so that all shared sensitivity inputs are one matrix-vector product.
    stacked: DMatrix<f64>,
}

impl Propagator {
    pub(crate) fn new(structure: &Structure, p: &Parameters, dt: f64) -> Self {
        let n = structure.n();
        let m_in = structure.m();
        let d0 = discretise(&p.a, &p.b, &DVector::zeros(n), dt);
        let g_int = integral_of_exp(&p.a, dt);
        let blocks: Vec<SensitivityBlocks> = structure
            .free_a
            .iter()
            .map(|&(i, j)| {
                let mut da = DMatrix::zeros(n, n);
                da[(i, j)] = 1.0;
                sensitivity_blocks(&p.a, &p.b, &da, &DMatrix::zeros(n, m_in), dt)
            })
            .chain(structure.free_b.iter().map(|&(i, j)| {
                // dGamma/dB_ij = G e_i e_j^T; A does not change.
                let mut d_gamma = DMatrix::zeros(n, m_in);
                d_gamma.set_column(j, &g_int.column(i));
                SensitivityBlocks {
                    d_phi: DMatrix::zeros(n, n),
                    d_gamma,
                    d_g: DMatrix::zeros(n, n),
                }
            }))
            .collect();
        let n_shared = blocks.len();
        let mut stacked = DMatrix::zeros(n * n_shared, n + m_in);
        for (c, bl) in blocks.iter().enumerate() {
            stacked.view_mut((c * n, 0), (n, n)).copy_from(&bl.d_phi);
            stacked
                .view_mut((c * n, n), (n, m_in))
                .copy_from(&bl.d_gamma);
        }
        Self {
            d0,
            g_int,
            blocks,
            stacked,
        }
    }

    /// The theta indices that move maneuver `k`: the shared ones, then its own.
    pub(crate) fn local(structure: &Structure, k: usize) -> Vec<usize> {
        let offset = structure.maneuver_offset(k);
        (0..structure.n_shared())
            .chain(offset..offset + structure.n_per_maneuver())
            .collect()
    }

    /// Runs maneuver `k`, calling `visit(sample, residual v, S)` with S = dy/dtheta (n x
    /// local) at every sample. (Generic rather than `dyn`, so that the visitor is inlined
    /// into the sample loop.)
    pub(crate) fn run<F>(
        &self,
        structure: &Structure,
        p: &Parameters,
        k: usize,
        man: &Maneuver,
        visit: &mut F,
    ) -> Result<(), String>
    where
        F: FnMut(usize, &DVector<f64>, &DMatrix<f64>),
    {
        let n = structure.n();
        let m_in = structure.m();
        let n_shared = structure.n_shared();
        let n_local = n_shared + structure.n_per_maneuver();
        let bias = &p.bias[k];
        let gamma_bias = &self.g_int * bias;
        // Per-maneuver constant parts of the sensitivity recursion: dG b for shared
        // parameters, G e_i for bias parameters.
        let constant: Vec<DVector<f64>> = (0..n_local)
            .map(|c| {
                if c < n_shared {
                    &self.blocks[c].d_g * bias
                } else if c - n_shared < structure.free_bias.len() {
                    self.g_int
                        .column(structure.free_bias[c - n_shared])
                        .into_owned()
                } else {
                    DVector::zeros(n)
                }
            })
            .collect();
        let fast4 = (n == 4 && m_in <= 2).then(|| Fast4 {
            n_a: structure.free_a.len(),
            phi: nalgebra::Matrix4::from_fn(|i, j| self.d0.phi[(i, j)]),
            d_phi: self
                .blocks
                .iter()
                .map(|bl| nalgebra::Matrix4::from_fn(|i, j| bl.d_phi[(i, j)]))
                .collect(),
            d_gamma: self
                .blocks
                .iter()
                .map(|bl| {
                    nalgebra::Matrix4x2::from_fn(
                        |i, j| if j < m_in { bl.d_gamma[(i, j)] } else { 0.0 },
                    )
                })
                .collect(),
            constant: constant
                .iter()
                .map(|c| nalgebra::Vector4::new(c[0], c[1], c[2], c[3]))
                .collect(),
        });
        // Buffers, so that the sample loop does not allocate.
        let n_out = structure.n_out();
        let mut sens = DMatrix::zeros(n, n_local);
        let mut next_sens = DMatrix::zeros(n, n_local);
        // Output sensitivities: the states' rows, then the extra outputs' rows.
        let mut out_sens = DMatrix::zeros(n_out, n_local);
        let extras: Vec<(DVector<f64>, DVector<f64>)> = structure
            .extra_outputs
            .iter()
            .map(|e| (e.c_row(&p.a), e.d_row(&p.b)))
            .collect();
        // How each local parameter enters each extra output directly, beyond C dx/dtheta:
        // y_e = C x + D u + b, so a parameter of its own row adds the state or input it
        // multiplies, and its own bias adds 1.
        let n_a = structure.free_a.len();
        let direct: Vec<Vec<Direct>> = structure
            .extra_outputs
            .iter()
            .map(|e| {
                (0..n_local)
                    .map(|c| {
                        if c < n_a {
                            let (i, j) = structure.free_a[c];
                            if e.measures_row(i) {
                                Direct::State(j)
                            } else {
                                Direct::None
                            }
                        } else if c < n_shared {
                            let (i, j) = structure.free_b[c - n_a];
                            if e.measures_row(i) {
                                Direct::Input(j)
                            } else {
                                Direct::None
                            }
                        } else if c - n_shared < structure.free_bias.len()
                            && e.measures_row(structure.free_bias[c - n_shared])
                        {
                            Direct::Unit
                        } else {
                            Direct::None
                        }
                    })
                    .collect()
            })
            .collect();
        if structure.estimate_x0 {
            // Initial sensitivities of x0 entries are unit vectors.
            let x0_start = n_shared + structure.free_bias.len();
            for i in 0..n {
                sens[(i, x0_start + i)] = 1.0;
            }
        }
        let mut x = p.x0[k].clone();
        let mut x_next = DVector::zeros(n);
        let mut v = DVector::zeros(n_out);
        let mut u = DVector::zeros(m_in);
        let mut u_direct = DVector::zeros(m_in);
        let mut xu = DVector::zeros(n + m_in);
        let mut forced = DVector::zeros(n * n_shared);
        for step in 0..man.u.nrows() {
            for j in 0..m_in {
                u[j] = man.u[(step, j)];
                u_direct[j] = man.u_direct[(step, j)];
            }
            for i in 0..n {
                v[i] = man.z[(step, i)] - x[i];
            }
            if extras.is_empty() {
                visit(step, &v, &sens);
            } else {
                out_sens.view_mut((0, 0), (n, n_local)).copy_from(&sens);
                for (q, ((e, (c_row, d_row)), direct)) in structure
                    .extra_outputs
                    .iter()
                    .zip(&extras)
                    .zip(&direct)
                    .enumerate()
                {
                    let o = n + q;
                    v[o] = man.z[(step, o)] - (c_row.dot(&x) + d_row.dot(&u_direct) + e.bias(bias));
                    let c_row = c_row.as_slice();
                    for (c, (column, how)) in
                        sens.as_slice().chunks_exact(n).zip(direct).enumerate()
                    {
                        // C dx/dtheta, plus the direct term.
                        let d = c_row.iter().zip(column).map(|(a, b)| a * b).sum::<f64>();
                        out_sens[(o, c)] = match *how {
                            Direct::None => d,
                            Direct::State(j) => d + x[j],
                            Direct::Input(j) => d + u_direct[j],
                            Direct::Unit => d + 1.0,
                        };
                    }
                }
                visit(step, &v, &out_sens);
            }
            // x_{k+1} = Phi x_k + Gamma u_k + gamma_b.
            x_next.copy_from(&gamma_bias);
            x_next.gemv(1.0, &self.d0.phi, &x, 1.0);
            x_next.gemv(1.0, &self.d0.gamma, &u, 1.0);
            // S_{k+1} = Phi S_k + [dPhi x_k + dGamma u_k + dG b] per shared parameter.
            if let Some(fast) = &fast4 {
                // Four states (every aircraft axis): fixed-size 4x4 products the compiler
                // unrolls, instead of the general routines' dispatch.
                let x4 = nalgebra::Vector4::new(x[0], x[1], x[2], x[3]);
                let u2 = nalgebra::Vector2::new(u[0], if m_in > 1 { u[1] } else { 0.0 });
                // Column-major n x n_local: column c is the four values at 4c.
                let columns = sens.as_slice().chunks_exact(4);
                let next_columns = next_sens.as_mut_slice().chunks_exact_mut(4);
                for (c, (s, dst)) in columns.zip(next_columns).enumerate() {
                    let s4 = nalgebra::Vector4::new(s[0], s[1], s[2], s[3]);
                    let mut next = fast.phi * s4 + fast.constant[c];
                    if c < fast.n_a {
                        next += fast.d_phi[c] * x4 + fast.d_gamma[c] * u2;
                    } else if c < n_shared {
                        // B entries leave Phi unchanged: only dGamma u.
                        next += fast.d_gamma[c] * u2;
                    }
                    dst.copy_from_slice(next.as_slice());
                }
            } else {
                next_sens.gemm(1.0, &self.d0.phi, &sens, 0.0);
                xu.rows_mut(0, n).copy_from(&x);
                xu.rows_mut(n, m_in).copy_from(&u);
                forced.gemv(1.0, &self.stacked, &xu, 0.0);
                for (c, add) in constant.iter().enumerate() {
                    let mut target = next_sens.column_mut(c);
                    target += add;
                    if c < n_shared {
                        target += forced.rows(c * n, n);
                    }
                }
            }
            std::mem::swap(&mut sens, &mut next_sens);
            std::mem::swap(&mut x, &mut x_next);
            if !x.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
                return Err(format!(
                    "maneuver {k} state reached {:.3e} at sample {step}",
                    x.amax()
                ));
            }
        }
        Ok(())
    }
}

/// One maneuver's share of M and the gradient, and its weighted pass.
pub(crate) struct ManeuverSums {
    information: DMatrix<f64>,
    gradient: DVector<f64>,
    output_gradients: DMatrix<f64>,
    pass: WeightedPass,
}

pub(crate) fn evaluate(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
    r: &DVector<f64>,
) -> Result<Evaluation, String> {
    let n = structure.n_out();
    let n_theta = structure.n_theta(maneuvers.len());
    let n_local = structure.n_shared() + structure.n_per_maneuver();
    let prop = Propagator::new(structure, p, maneuvers[0].dt_s);
    // An unmeasured state's output has no weight.
    let r_inv = DVector::from_fn(r.len(), |i, _| {
        if structure.is_measured(i) {
            1.0 / r[i]
        } else {
            0.0
        }
    });
    let w_sqrt = r_inv.map(f64::sqrt);
    // Maneuvers are independent given theta: each is run on its own thread (rayon), and
    // the per-maneuver sums are added in maneuver order, so the result does not depend on
    // the number of threads.
    let per_maneuver: Vec<Result<ManeuverSums, String>> = maneuvers
        .par_iter()
        .enumerate()
        .map(|(k, man)| {
            let len = man.z.nrows();
            // All samples' S rows stacked as the columns of an n_local x (len n) matrix,
            // weighted by R^-1/2, so that M = S' R^-1 S and g = S' R^-1 v are one large
            // product each (3.40), (3.41); each sample writes contiguous memory.
            let mut rows: Vec<f64> = Vec::with_capacity(n_local * len * n);
            let mut residual = DVector::zeros(len * n);
            prop.run(structure, p, k, man, &mut |step, v, sens| {
                // The samples come in order, and each one's n columns of rows_t are one
                // contiguous n_local x n block: the weighted transpose of S (column-major
                // n x n_local, entry (i, c) at c n + i).
                let src = sens.as_slice();
                for i in 0..n {
                    let w = w_sqrt[i];
                    residual[step * n + i] = w * v[i];
                    rows.extend(src.chunks_exact(n).map(|column| w * column[i]));
                }
            })?;
            let rows_t = DMatrix::from_vec(n_local, len * n, rows);
            let m_local = &rows_t * transposed_view(&rows_t);
            let gradient = &rows_t * &residual;
            let mut output_gradients = DMatrix::zeros(n_local, n);
            for (col, (s, v)) in rows_t.column_iter().zip(residual.iter()).enumerate() {
                output_gradients.column_mut(col % n).axpy(*v, &s, 1.0);
            }
            Ok(ManeuverSums {
                information: m_local,
                gradient,
                output_gradients,
                pass: WeightedPass::new(rows_t, residual),
            })
        })
        .collect();
    let mut information = DMatrix::zeros(n_theta, n_theta);
    let mut gradient = DVector::zeros(n_theta);
    let mut output_gradients = DMatrix::zeros(n_theta, n);
    let mut passes = Vec::with_capacity(maneuvers.len());
    for (k, result) in per_maneuver.into_iter().enumerate() {
        let ManeuverSums {
            information: m_local,
            gradient: g_local,
            output_gradients: h_local,
            pass,
        } = result?;
        passes.push(pass);
        let local = Propagator::local(structure, k);
        for (a_idx, &ga) in local.iter().enumerate() {
            gradient[ga] += g_local[a_idx];
            for i in 0..n {
                output_gradients[(ga, i)] += h_local[(a_idx, i)];
            }
            for (b_idx, &gb) in local.iter().enumerate() {
                information[(ga, gb)] += m_local[(a_idx, b_idx)];
            }
        }
    }
    Ok(Evaluation {
        information,
        gradient,
        output_gradients,
        passes,
    })
}

/// The transpose of `m` as a view of its own storage (row stride 1 becomes column stride),
/// so that a product with it goes through the blocked GEMM without copying `m`.
pub(crate) fn transposed_view(m: &DMatrix<f64>) -> nalgebra::DMatrixView<'_, f64, Dyn, Dyn> {
    nalgebra::DMatrixView::from_slice_with_strides(m.as_slice(), m.ncols(), m.nrows(), m.nrows(), 1)
}

/// R = diag(1/N sum v v') over all maneuvers (3.42), floored to avoid a zero weight.
pub(crate) fn residual_covariance(
    structure: &Structure,
    p: &Parameters,
    maneuvers: &[Maneuver],
) -> Result<DVector<f64>, String> {
    let n = structure.n_out();
    let mut sum = DVector::<f64>::zeros(n);
    let mut count = 0usize;
    for (k, m) in maneuvers.iter().enumerate() {
        let v = &m.z - simulate_outputs(structure, p, k, m);
        for i in 0..n {
            sum[i] += v.column(i).norm_squared();
        }
        count += m.z.nrows();
    }
    if !sum.iter().all(|x| x.is_finite()) {
        return Err("non-finite residuals".to_owned());
    }
    Ok(r_from_rss(structure, &sum, count))
}

/// R re-estimated from the residual sums of squares `rss` over `n` samples (3.42), floored at
/// [`R_FLOOR`] and with every unmeasured output's entry at 1 ([`measured_r`]).
pub(crate) fn r_from_rss(structure: &Structure, rss: &DVector<f64>, n: usize) -> DVector<f64> {
    measured_r(structure, (rss / n as f64).map(|x| x.max(R_FLOOR)))
}

/// The maximum-likelihood cost (N/2) ln det R over `n` samples (Klein & Morelli 2006, eq.
/// 6.26): with R re-estimated from the residuals, the cost the iteration lowers.
pub(crate) fn ml_cost(r: &DVector<f64>, n: usize) -> f64 {
    0.5 * n as f64 * r.iter().map(|v| v.ln()).sum::<f64>()
}

/// `r` with the entry of every unmeasured output set to 1 (no weight is taken from it, and
/// it adds nothing to ln det R).
pub(crate) fn measured_r(structure: &Structure, mut r: DVector<f64>) -> DVector<f64> {
    for &i in &structure.unmeasured {
        r[i] = 1.0;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixed-size simulation of four states is the general one to the bit.
    #[test]
    fn the_four_state_simulation_is_the_general_one() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                -0.4, -0.6, 6.4, -9.8, -0.6, -4.3, 18.2, -0.8, -0.1, -2.1, -2.8, 0.0, 0.0, 0.0,
                1.0, 0.0,
            ],
        );
        let b = DMatrix::from_row_slice(4, 2, &[11.7, 0.001, -0.4, 0.0, -33.7, 0.0, 0.0, 0.0]);
        let bias = DVector::from_column_slice(&[0.01, -0.02, 0.003, 0.0]);
        let d = discretise(&a, &b, &bias, 0.02);
        let u = DMatrix::from_fn(500, 2, |k, j| ((k * (j + 3)) % 17) as f64 * 0.01 - 0.08);
        let man = Maneuver::held(0.02, u, DMatrix::zeros(500, 4));
        let x0 = DVector::from_column_slice(&[0.3, -0.1, 0.02, 0.01]);
        let fixed = run(&d, &x0, &man);
        let general = run_in(Dyn(4), &d, &x0, &man);
        assert!(fixed.iter().any(|x| x.abs() > 0.1));
        assert!(
            fixed
                .iter()
                .zip(general.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}
