//! Relative degree of a barrier with respect to the input, through the dynamics.
//!
//! With `D_1` the states of `x_{t+1}` that structurally depend on `u_t` and `D_{j+1}` the states
//! of `x_{t+j+1}` that depend on some state in `D_j`, the degree of a barrier is the least
//! `j >= 1` such that the barrier depends on a state in `D_j`. Dependence is the sparsity of the
//! exact (folded) Jacobians, so an input that cancels out does not count.

/// Sparsity of the dynamics: `fx[i]` lists the states `x_{t+1}[i]` reads, `fu[i]` whether it
/// reads any input.
pub struct DynamicsSparsity {
    /// States read by each dynamics row.
    pub fx: Vec<Vec<usize>>,
    /// Whether each dynamics row reads an input.
    pub fu: Vec<bool>,
}

/// The relative degree of a barrier reading the states `barrier_states`, or `None` when the
/// input never reaches it (checked up to `j = nx + 1`, after which the sets repeat).
pub fn relative_degree(dyn_sp: &DynamicsSparsity, barrier_states: &[usize]) -> Option<usize> {
    let nx = dyn_sp.fu.len();
    let mut set: Vec<bool> = dyn_sp.fu.clone();
    for j in 1..=nx + 1 {
        if barrier_states.iter().any(|&s| s < nx && set[s]) {
            return Some(j);
        }
        let next: Vec<bool> = dyn_sp
            .fx
            .iter()
            .map(|reads| reads.iter().any(|&l| l < nx && set[l]))
            .collect();
        set = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_of_integrators() {
        // p+ = p + v, v+ = v + u: the input reaches v after one step and p after two.
        let sp = DynamicsSparsity {
            fx: vec![vec![0, 1], vec![1]],
            fu: vec![false, true],
        };
        assert_eq!(relative_degree(&sp, &[0]), Some(2));
        assert_eq!(relative_degree(&sp, &[1]), Some(1));
        let dead = DynamicsSparsity {
            fx: vec![vec![0], vec![1]],
            fu: vec![false, true],
        };
        assert_eq!(relative_degree(&dead, &[0]), None);
    }
}
