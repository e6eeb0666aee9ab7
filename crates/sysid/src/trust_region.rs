//! The output-error fit by argmin's trust-region method (Nocedal & Wright Ch. 4, Steihaug's
//! conjugate-gradient subproblem), on the same maximum-likelihood cost as [`crate::fit`], so
//! that the two can be measured against each other (feature `argmin`; the bench `solvers`).
//!
//! The cost is (N/2) ln det R(theta) with R re-estimated from the residuals (3.42), its
//! gradient -g and its Hessian the Gauss-Newton M (3.40), all in coordinates scaled by
//! sqrt(diag M) at the start (Moré's scaling), so that the trust radius is about one standard
//! error in every direction.
#![allow(non_snake_case)]

use crate::crb::pseudo_inverse_blocked;
use crate::oe::{Maneuver, convergence_step, max_step_over_std, r_coupling};
use crate::sensitivity::{Evaluation, cost, evaluate, ml_cost, r_from_rss, residual_covariance};
use crate::{Parameters, Structure};
use argmin::core::{CostFunction, Error, Executor, Gradient, Hessian};
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;

/// What a trust-region run did.
#[derive(Clone, Debug)]
pub struct TrustRegionRun {
    /// The parameters it ended at.
    pub params: Parameters,
    /// The maximum-likelihood cost at each accepted iterate, from the start.
    pub cost_history: Vec<f64>,
    /// The first accepted iterate at which the Gauss-Newton step moved no parameter by more
    /// than `step_over_std_tol` standard errors, if one did.
    pub converged_at: Option<usize>,
}

struct Problem<'a> {
    structure: &'a Structure,
    template: Parameters,
    maneuvers: &'a [Maneuver],
    n_total: usize,
    /// theta = x / scale.
    scale: DVector<f64>,
    step_over_std_tol: f64,
    svd_cutoff: f64,
    /// The last evaluation, by the x it was made at (gradient and Hessian share it).
    last: RefCell<Option<(DVector<f64>, Evaluation)>>,
    costs: RefCell<Vec<f64>>,
    converged_at: RefCell<Option<usize>>,
}

impl Problem<'_> {
    fn params(&self, x: &DVector<f64>) -> Parameters {
        let mut p = self.template.clone();
        self.structure.unpack(&x.component_div(&self.scale), &mut p);
        p
    }

    /// R re-estimated at `p`, and the cost (N/2) ln det R.
    fn r_and_cost(&self, p: &Parameters) -> Option<(DVector<f64>, f64)> {
        let r0 = DVector::from_element(self.structure.n_out(), 1.0);
        let (_, rss) = cost(self.structure, p, self.maneuvers, &r0).ok()?;
        let r = r_from_rss(self.structure, &rss, self.n_total);
        let c = ml_cost(&r, self.n_total);
        c.is_finite().then_some((r, c))
    }

    fn evaluation(&self, x: &DVector<f64>) -> Result<(), Error> {
        if matches!(&*self.last.borrow(), Some((at, _)) if at == x) {
            return Ok(());
        }
        let p = self.params(x);
        let (r, c) = self
            .r_and_cost(&p)
            .ok_or_else(|| Error::msg("the model diverged in simulation"))?;
        let ev = evaluate(self.structure, &p, self.maneuvers, &r).map_err(Error::msg)?;
        let mut costs = self.costs.borrow_mut();
        costs.push(c);
        // Convergence as the built-in iteration judges it ([`crate::fit`]).
        let (m_inv, _) = pseudo_inverse_blocked(
            &ev.information,
            self.structure.n_shared(),
            self.structure.n_per_maneuver(),
            self.svd_cutoff,
        );
        let step = convergence_step(&m_inv, &r_coupling(&ev, self.n_total), &ev.gradient);
        let worst = max_step_over_std(&step, &m_inv.diagonal().map(|v| v.max(0.0).sqrt()));
        let mut converged = self.converged_at.borrow_mut();
        if converged.is_none() && worst < self.step_over_std_tol {
            *converged = Some(costs.len() - 1);
        }
        *self.last.borrow_mut() = Some((x.clone(), ev));
        Ok(())
    }
}

impl Problem<'_> {
    /// `f` of the evaluation at `x` (made if it is not the last one).
    fn at<T>(&self, x: &DVector<f64>, f: impl FnOnce(&Evaluation) -> T) -> Result<T, Error> {
        self.evaluation(x)?;
        let last = self.last.borrow();
        let (_, ev) = last.as_ref().ok_or_else(|| Error::msg("no evaluation"))?;
        Ok(f(ev))
    }
}

impl CostFunction for Problem<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, Error> {
        // A step into a diverging model costs more than any other.
        Ok(self
            .r_and_cost(&self.params(x))
            .map_or(f64::MAX, |(_, c)| c))
    }
}

impl Gradient for Problem<'_> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Self::Gradient, Error> {
        self.at(x, |ev| -ev.gradient.component_div(&self.scale))
    }
}

impl Hessian for Problem<'_> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, Error> {
        let s = &self.scale;
        self.at(x, |ev| {
            DMatrix::from_fn(s.len(), s.len(), |i, j| {
                ev.information[(i, j)] / (s[i] * s[j])
            })
        })
    }
}

/// Runs `iterations` trust-region iterations from `initial` (typically the equation-error
/// start), each accepted iterate's cost recorded.
///
/// # Errors
/// When the model diverges at an accepted iterate or argmin fails.
pub fn fit_trust_region(
    structure: &Structure,
    initial: &Parameters,
    maneuvers: &[Maneuver],
    iterations: u64,
    step_over_std_tol: f64,
    svd_cutoff: f64,
) -> Result<TrustRegionRun, String> {
    let n_total = maneuvers.iter().map(|m| m.z.nrows()).sum::<usize>();
    let r = residual_covariance(structure, initial, maneuvers)?;
    let ev = evaluate(structure, initial, maneuvers, &r)?;
    let scale = ev
        .information
        .diagonal()
        .map(|v| v.max(f64::MIN_POSITIVE).sqrt());
    let x0 = structure.pack(initial).component_mul(&scale);
    let problem = Problem {
        structure,
        template: initial.clone(),
        maneuvers,
        n_total,
        scale,
        step_over_std_tol,
        svd_cutoff,
        last: RefCell::new(None),
        costs: RefCell::new(Vec::new()),
        converged_at: RefCell::new(None),
    };
    let solver = TrustRegion::new(Steihaug::new().with_max_iters(50));
    let result = Executor::new(problem, solver)
        .configure(|state| state.param(x0).max_iters(iterations))
        .run()
        .map_err(|e| e.to_string())?;
    let problem = result
        .problem
        .problem
        .ok_or_else(|| "argmin kept the problem".to_owned())?;
    let best = result
        .state
        .best_param
        .ok_or_else(|| "no iterate".to_owned())?;
    Ok(TrustRegionRun {
        params: problem.params(&best),
        cost_history: problem.costs.into_inner(),
        converged_at: problem.converged_at.into_inner(),
    })
}
