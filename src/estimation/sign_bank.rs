//! A filter that tolerates a command whose sign flips somewhere on the board (scenario 2b's
//! reversed linkage, or a servo mounted the other way round): two Kalman filters run side by
//! side, one assuming the command acts as given and one assuming it acts negated, and the one
//! whose innovations are likelier leads. The filter that falls behind is restarted from the
//! leader's state, so it is ready the moment the sign really changes; the state is continuous
//! across a flip, only its input's sign is not.

use serde::{Deserialize, Serialize};

use super::kalman::{AxisFilter, MeasurementOutcome};
use super::model::State;

/// How the pair weighs its evidence (docs/tuning.md#the-sign-tolerant-pair-everywhere); a loop
/// setting, carried by the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SignTuning {
    /// Forgetting of the innovation evidence per tick (0.9: about 10 ticks of memory).
    pub forget: f64,
    /// Evidence (twice the log-likelihood ratio) the trailing filter needs over the leader to
    /// take over.
    pub switch_gap: f64,
    /// Evidence by which the trailing filter may fall behind before it is restarted from the
    /// leader.
    pub restart_gap: f64,
    /// Normalised innovations count at most this much (an outlier must not decide the sign).
    pub nis_cap: f64,
    /// Ticks after the ball last touched a wall during which innovations are no evidence of the
    /// sign: a wall stops the ball as no linear model does, and a bounce can make the negated
    /// filter lead (docs/tuning.md#wall_hold_ticks).
    pub wall_hold_ticks: u32,
}

impl Default for SignTuning {
    fn default() -> Self {
        SignTuning {
            forget: 0.9,
            switch_gap: 20.0,
            restart_gap: 40.0,
            nis_cap: 16.0,
            wall_hold_ticks: 10,
        }
    }
}

impl SignTuning {
    /// What no pair can run by, named by its entry.
    pub fn check(&self) -> Result<(), String> {
        if !(self.forget.is_finite() && self.forget > 0.0 && self.forget < 1.0) {
            return Err(format!(
                "sign.forget is {}; it must lie between 0 and 1",
                self.forget
            ));
        }
        for (name, v) in [
            ("switch_gap", self.switch_gap),
            ("restart_gap", self.restart_gap),
            ("nis_cap", self.nis_cap),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("sign.{name} is {v}; it must be a positive number"));
            }
        }
        if self.restart_gap < self.switch_gap {
            return Err(format!(
                "sign.restart_gap ({}) is below sign.switch_gap ({}): the trailing filter would \
                 be restarted before it could ever lead",
                self.restart_gap, self.switch_gap
            ));
        }
        Ok(())
    }
}

/// Two filters of one axis: the command's sign as given (index 0) and negated (index 1).
#[derive(Debug, Clone)]
pub struct SignTolerantFilter {
    filters: [AxisFilter; 2],
    /// Whether the negated filter runs at all (without it this is one plain filter).
    tolerant: bool,
    /// Forgetting sum of −2·log-likelihood of each filter's innovations.
    evidence: [f64; 2],
    leader: usize,
    /// Ticks left during which the evidence stands still (see [`SignTuning::wall_hold_ticks`]).
    held: u32,
    tuning: SignTuning,
}

impl SignTolerantFilter {
    /// The pair started from `filter`; with `tolerant` false, only the filter as given runs.
    pub fn new(filter: AxisFilter, tolerant: bool, tuning: SignTuning) -> SignTolerantFilter {
        SignTolerantFilter {
            filters: [filter.clone(), filter],
            tolerant,
            // The command acts as given until the innovations say otherwise.
            evidence: [0.0, tuning.restart_gap / 2.0],
            leader: 0,
            held: 0,
            tuning,
        }
    }

    /// The leading filter's estimate.
    pub fn leader(&self) -> &AxisFilter {
        &self.filters[self.leader]
    }

    /// The sign the command currently appears to act with: +1 or −1.
    pub fn sign(&self) -> f64 {
        if self.leader == 0 { 1.0 } else { -1.0 }
    }

    pub fn state(&self) -> &State {
        self.leader().state()
    }

    /// The leading filter's plate tilt (horn and play).
    pub fn plate_angle(&self) -> f64 {
        self.leader().plate_angle()
    }

    pub fn is_stale(&self) -> bool {
        self.leader().is_stale()
    }

    pub fn tick(&self) -> u64 {
        self.leader().tick()
    }

    /// Constrains the ball's position and velocity in both filters (see
    /// [`AxisFilter::constrain_ball`]).
    pub fn constrain_ball(&mut self, f: impl Fn(f64, f64) -> (f64, f64)) {
        for filter in &mut self.filters {
            filter.constrain_ball(&f);
        }
    }

    /// The ball touches a wall: for a while the innovations say nothing about the sign.
    pub fn hold_sign(&mut self) {
        self.held = self.tuning.wall_hold_ticks;
    }

    /// Advances one tick with the command `u` as given.
    pub fn predict(&mut self, u: f64) {
        self.held = self.held.saturating_sub(1);
        self.filters[0].predict(u);
        if self.tolerant {
            self.filters[1].predict(-u);
        }
    }

    /// A measured position `z` of tick `tick`; returns what the leader made of it.
    pub fn update(&mut self, z: f64, tick: u64) -> MeasurementOutcome {
        if !self.tolerant {
            return self.filters[0].update(z, tick);
        }
        let mut outcomes = [MeasurementOutcome::Invalid; 2];
        let counts = self.held == 0;
        let t = self.tuning;
        for (k, f) in self.filters.iter_mut().enumerate() {
            f.clear_innovation();
            outcomes[k] = f.update(z, tick);
            if let Some(nu) = f.last_innovation().filter(|_| counts) {
                let s = f.last_innovation_variance();
                let nis = (nu * nu / s).min(t.nis_cap);
                self.evidence[k] = t.forget * self.evidence[k] + nis + s.ln();
            }
        }
        let other = 1 - self.leader;
        if self.evidence[other] + t.switch_gap < self.evidence[self.leader] {
            self.leader = other;
        }
        let (lead, trail) = (self.leader, 1 - self.leader);
        if self.evidence[trail] > self.evidence[lead] + t.restart_gap {
            self.filters[trail] = self.filters[lead].clone();
            self.evidence[trail] = self.evidence[lead] + t.restart_gap / 2.0;
        }
        outcomes[self.leader]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::kalman::FilterTuning;
    use crate::estimation::model::{AxisModel, Discretisation};
    use crate::rng::SplitMix64;

    /// RMS velocity error of a plain filter and of the bank on a ball whose command acts
    /// negated while its position is below zero.
    fn velocity_errors(reversed_below_zero: bool) -> (f64, f64, usize) {
        let model = AxisModel::default().discretise(0.02, Discretisation::ZeroOrderHold);
        let tuning = FilterTuning::default();
        let mut plain = AxisFilter::new(model, tuning, 0.0, 4);
        let mut bank = SignTolerantFilter::new(plain.clone(), true, SignTuning::default());
        let mut rng = SplitMix64::new(7);
        let mut truth = State::zeros();
        let (mut e_plain, mut e_bank, mut negative_ticks) = (0.0, 0.0, 0);
        let n = 3000;
        for k in 0..n {
            // A PD command toward a target that swings between ±5 cm, so the ball spends time
            // on both sides of zero.
            let target = if (k / 150) % 2 == 0 { 0.05 } else { -0.05 };
            let u_cmd = (2.0 * (target - truth[0]) - 1.0 * truth[1]).clamp(-0.1, 0.1);
            let reversed = reversed_below_zero && truth[0] < 0.0;
            negative_ticks += usize::from(reversed);
            let u_applied = if reversed { -u_cmd } else { u_cmd };
            truth = model.step(&truth, u_applied);
            let z = truth[0] + tuning.measurement_sigma * rng.gauss();
            plain.predict(u_cmd);
            plain.update(z, plain.tick());
            bank.predict(u_cmd);
            bank.update(z, bank.tick());
            if k > 100 {
                e_plain += (plain.state()[1] - truth[1]).powi(2);
                e_bank += (bank.state()[1] - truth[1]).powi(2);
            }
        }
        let m = (n - 101) as f64;
        ((e_plain / m).sqrt(), (e_bank / m).sqrt(), negative_ticks)
    }

    /// The first gaps: a pair that switches within 100 ticks of a command acting negated from
    /// rest; the default's wider gaps, chosen against false switches, do not in that time.
    const QUICK: SignTuning = SignTuning {
        forget: 0.9,
        switch_gap: 3.0,
        restart_gap: 12.0,
        nis_cap: 16.0,
        wall_hold_ticks: 10,
    };

    #[test]
    fn a_ball_held_at_a_wall_is_no_evidence_of_the_sign() {
        let model = AxisModel::default().discretise(0.02, Discretisation::ZeroOrderHold);
        let tuning = FilterTuning::default();
        let mut free = SignTolerantFilter::new(AxisFilter::new(model, tuning, 0.0, 4), true, QUICK);
        let mut held = free.clone();
        // The command pushes one way, the ball moves the other: evidence for a negated sign.
        let mut truth = State::zeros();
        for _ in 0..100 {
            truth = model.step(&truth, -0.05);
            for bank in [&mut free, &mut held] {
                bank.predict(0.05);
            }
            held.hold_sign();
            free.update(truth[0], free.tick());
            held.update(truth[0], held.tick());
        }
        assert_eq!(free.sign(), -1.0, "the free pair must see the flip");
        assert_eq!(held.sign(), 1.0);
    }

    #[test]
    fn the_evidence_it_needs_is_its_tuning() {
        let model = AxisModel::default().discretise(0.02, Discretisation::ZeroOrderHold);
        let filter = AxisFilter::new(model, FilterTuning::default(), 0.0, 4);
        let demanding = SignTuning {
            switch_gap: 1e4,
            restart_gap: 1e4,
            ..SignTuning::default()
        };
        let mut usual = SignTolerantFilter::new(filter.clone(), true, QUICK);
        let mut slow = SignTolerantFilter::new(filter, true, demanding);
        let mut truth = State::zeros();
        for _ in 0..100 {
            truth = model.step(&truth, -0.05);
            for bank in [&mut usual, &mut slow] {
                bank.predict(0.05);
                bank.update(truth[0], bank.tick());
            }
        }
        assert_eq!(usual.sign(), -1.0, "the quick pair must see the flip");
        assert_eq!(
            slow.sign(),
            1.0,
            "a gap of 10⁴ is more than 100 ticks can give"
        );
    }

    #[test]
    fn follows_a_command_whose_sign_flips_in_half_the_board() {
        let (plain, bank, reversed_ticks) = velocity_errors(true);
        assert!(reversed_ticks > 500, "the test must exercise the reversal");
        assert!(
            bank < plain / 3.0,
            "bank {bank:.4} m/s against plain {plain:.4} m/s"
        );
    }

    #[test]
    fn costs_little_where_the_sign_never_flips() {
        let (plain, bank, _) = velocity_errors(false);
        assert!(
            bank < plain * 1.3,
            "bank {bank:.4} m/s against plain {plain:.4} m/s"
        );
    }
}
