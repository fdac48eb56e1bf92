//! A copy of one iterate of the SQP: the primal point and the multipliers of the
//! constraints and of the lower and upper bounds.

use super::SqpSolver;
use crate::nlp::Nlp;
use crate::qp::QpBackend;
use crate::status::InputError;

/// A copy of one iterate: primal point and multipliers (constraints, lower bounds, upper
/// bounds, in the orders of [`SqpSolver::multipliers`] and its bound multipliers). Made by
/// [`SqpSolver::new_iterate`] (or [`OcpSolver::new_iterate`](crate::OcpSolver::new_iterate))
/// with the solver's sizes, so that saving and restoring never allocate: a caller keeps a
/// plan while it tries others, and the solver itself keeps its best feasible iterate, the
/// start of a solve and the verdict of the multistart this way.
#[derive(Clone, Debug, PartialEq)]
pub struct Iterate {
    z: Vec<f64>,
    lam: Vec<f64>,
    mul: Vec<f64>,
    muu: Vec<f64>,
}

impl Iterate {
    pub(crate) fn new(n: usize, m: usize, nl: usize, nu: usize) -> Self {
        Iterate {
            z: vec![0.0; n],
            lam: vec![0.0; m],
            mul: vec![0.0; nl],
            muu: vec![0.0; nu],
        }
    }

    /// The primal point.
    pub fn primal(&self) -> &[f64] {
        &self.z
    }

    /// Copies the iterate `(z, lam, mul, muu)` in (lengths as made).
    pub(crate) fn save(&mut self, z: &[f64], lam: &[f64], mul: &[f64], muu: &[f64]) {
        self.z.copy_from_slice(z);
        self.lam.copy_from_slice(lam);
        self.mul.copy_from_slice(mul);
        self.muu.copy_from_slice(muu);
    }

    /// Copies the saved iterate out into `(z, lam, mul, muu)` (lengths as made).
    pub(crate) fn restore(&self, z: &mut [f64], lam: &mut [f64], mul: &mut [f64], muu: &mut [f64]) {
        z.copy_from_slice(&self.z);
        lam.copy_from_slice(&self.lam);
        mul.copy_from_slice(&self.mul);
        muu.copy_from_slice(&self.muu);
    }

    /// `Ok` when the sizes are those of a solver with these vectors.
    fn fits(&self, z: &[f64], lam: &[f64], mul: &[f64], muu: &[f64]) -> Result<(), InputError> {
        for (what, have, want) in [
            ("iterate primal", self.z.len(), z.len()),
            ("iterate multipliers", self.lam.len(), lam.len()),
            ("iterate lower bound multipliers", self.mul.len(), mul.len()),
            ("iterate upper bound multipliers", self.muu.len(), muu.len()),
        ] {
            if have != want {
                return Err(InputError::WrongLength {
                    what,
                    expected: want,
                    got: have,
                });
            }
        }
        Ok(())
    }
}

impl<P: Nlp, B: QpBackend> SqpSolver<P, B> {
    /// A zeroed [`Iterate`] of this solver's sizes (allocates once).
    pub fn new_iterate(&self) -> Iterate {
        Iterate::new(self.z.len(), self.lam.len(), self.mul.len(), self.muu.len())
    }

    /// Copies the current iterate into `into`.
    ///
    /// # Errors
    /// `into` was made for a solver of other sizes; it is left unchanged.
    pub fn save_iterate(&self, into: &mut Iterate) -> Result<(), InputError> {
        into.fits(&self.z, &self.lam, &self.mul, &self.muu)?;
        into.save(&self.z, &self.lam, &self.mul, &self.muu);
        Ok(())
    }

    /// Makes `from` the iterate the next solve starts from (warm).
    ///
    /// # Errors
    /// `from` was made for a solver of other sizes; nothing is changed.
    pub fn restore_iterate(&mut self, from: &Iterate) -> Result<(), InputError> {
        from.fits(&self.z, &self.lam, &self.mul, &self.muu)?;
        from.restore(&mut self.z, &mut self.lam, &mut self.mul, &mut self.muu);
        self.warm = true;
        Ok(())
    }
}
