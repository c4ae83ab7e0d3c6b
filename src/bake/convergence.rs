//! When to stop sampling a set family (a view-box face's patches in F, a back patch's mirror
//! cells in G): docs/METHOD.md's "until the union tends to be unchanged", made precise as "the
//! last K eye points together added at most `stop_growth` × the entries held".

use std::collections::VecDeque;

use crate::pvs::params::BakeParams;

#[derive(Clone, Debug)]
pub struct Convergence {
    window: VecDeque<u32>,
    entries: u64,
    k: usize,
    growth: f64,
}

impl Convergence {
    pub fn new(params: &BakeParams) -> Self {
        Convergence {
            window: VecDeque::new(),
            entries: 0,
            k: params.stop_after.max(1) as usize,
            growth: params.stop_growth as f64,
        }
    }

    /// One more eye point, which added `added` new entries.
    pub fn record(&mut self, added: u32) {
        self.entries += added as u64;
        self.window.push_back(added);
        if self.window.len() > self.k {
            self.window.pop_front();
        }
    }

    /// Have the last K eye points together added little enough?
    pub fn converged(&self) -> bool {
        self.window.len() == self.k
            && self.window.iter().map(|&a| a as f64).sum::<f64>() <= self.growth * self.entries as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(k: u32, growth: f32) -> BakeParams {
        let mut p = BakeParams::preset(crate::pvs::Preset::Fast, [1, 1, 1], 1, 1, 1);
        p.stop_after = k;
        p.stop_growth = growth;
        p
    }

    #[test]
    fn strict_rule_needs_k_samples_adding_nothing() {
        let mut c = Convergence::new(&params(3, 0.0));
        for a in [50, 0, 0] {
            c.record(a);
        }
        assert!(!c.converged(), "the window still holds the first sample");
        c.record(0);
        assert!(c.converged());
        c.record(1);
        assert!(!c.converged());
    }

    #[test]
    fn relative_rule_tolerates_flicker() {
        let mut c = Convergence::new(&params(2, 0.01));
        c.record(1000);
        c.record(3);
        assert!(!c.converged(), "1003 in the window");
        c.record(4);
        // 7 new entries over the last two samples, 1007 held: 0.7 % ≤ 1 %.
        assert!(c.converged());
        c.record(20);
        assert!(!c.converged());
    }
}
