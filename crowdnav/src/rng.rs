//! numpy's legacy random generator (`numpy.random.seed` / `RandomState`): MT19937 seeded with
//! `init_genrand`, doubles built from two 32-bit outputs.
//!
//! CrowdNav seeds this generator once per test case, so the scenario depends on reproducing it
//! bit for bit.

const N: usize = 624;
const M: usize = 397;
const MATRIX_A: u32 = 0x9908_b0df;
const UPPER_MASK: u32 = 0x8000_0000;
const LOWER_MASK: u32 = 0x7fff_ffff;

/// The Mersenne Twister MT19937 with numpy's legacy seeding and double conversion.
#[derive(Clone)]
pub struct Mt19937 {
    state: [u32; N],
    index: usize,
}

impl std::fmt::Debug for Mt19937 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mt19937")
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

impl Mt19937 {
    /// Seeds the generator as `numpy.random.seed(seed)` does (`init_genrand`).
    pub fn new(seed: u32) -> Self {
        let mut state = [0u32; N];
        state[0] = seed;
        for i in 1..N {
            let prev = state[i - 1];
            state[i] = 1_812_433_253u32
                .wrapping_mul(prev ^ (prev >> 30))
                .wrapping_add(i as u32);
        }
        Mt19937 { state, index: N }
    }

    fn twist(&mut self) {
        for i in 0..N {
            let y = (self.state[i] & UPPER_MASK) | (self.state[(i + 1) % N] & LOWER_MASK);
            let mut next = self.state[(i + M) % N] ^ (y >> 1);
            if y & 1 != 0 {
                next ^= MATRIX_A;
            }
            self.state[i] = next;
        }
        self.index = 0;
    }

    /// The next tempered 32-bit output.
    pub fn next_u32(&mut self) -> u32 {
        if self.index >= N {
            self.twist();
        }
        let mut y = self.state[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^= y >> 18;
        y
    }

    /// A double in [0, 1) with 53 random bits, as `numpy.random.random()`.
    pub fn random(&mut self) -> f64 {
        let a = (self.next_u32() >> 5) as f64;
        let b = (self.next_u32() >> 6) as f64;
        (a * 67_108_864.0 + b) / 9_007_199_254_740_992.0
    }

    /// `numpy.random.uniform(lo, hi)`: `lo + (hi - lo) * random()`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.random()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_outputs_match_numpy_seed_1000() {
        let mut g = Mt19937::new(1000);
        let got: Vec<u32> = (0..4).map(|_| g.next_u32()).collect();
        assert_eq!(got, vec![2807145907, 882709079, 493951047, 2621574848]);
    }

    #[test]
    fn first_doubles_match_numpy_seed_1000() {
        let mut g = Mt19937::new(1000);
        assert_eq!(g.random(), 0.6535895854646095);
        assert_eq!(g.random(), 0.11500694312440574);
        assert_eq!(g.random(), 0.9502828643490245);
    }

    #[test]
    fn uniform_scales_random() {
        let mut a = Mt19937::new(7);
        let mut b = Mt19937::new(7);
        let r = a.random();
        assert_eq!(b.uniform(0.5, 1.5), 0.5 + 1.0 * r);
    }

    #[test]
    fn many_outputs_cross_a_twist() {
        let mut g = Mt19937::new(1000);
        for _ in 0..2000 {
            let x = g.random();
            assert!((0.0..1.0).contains(&x));
        }
    }
}
