//! Property tests of the analytic model (Eqs. 3.1, 3.3, 4.2; App. B).

use granbub_model::fluidization::archimedes_from_re_mf;
use granbub_model::{gas_shift, neutral_buoyancy, ModelInputs};
use proptest::prelude::*;

const EPS: f64 = 0.4;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// App. B: an infinitely small cluster (W* = 0) is neutrally buoyant at Δρ* = 1 for every d*,
    /// when Ar_b is consistent with Re_b (U = U_mf,b).
    #[test]
    fn w_star_zero_gives_unit_density_ratio(
        d in 0.01f64..100.0,
        re_b in 0.01f64..1e4,
        eps in 0.2f64..0.8,
    ) {
        let ar_b = archimedes_from_re_mf(re_b, eps);
        let nb = neutral_buoyancy::delta_rho_nb(d, 0.0, re_b, ar_b, eps);
        prop_assert!((nb - 1.0).abs() < 1e-12, "d*={} Re_b={} ε={}: {}", d, re_b, eps, nb);
    }

    /// Section 3: U_c* → 1 as W* → 1⁻ (the cluster fills the bed).
    #[test]
    fn full_width_cluster_has_no_gas_shift(d in 0.1f64..10.0, re_b in 0.1f64..1e3, gap_exp in 6.0f64..12.0) {
        let w = 1.0 - 10f64.powf(-gap_exp);
        let gs = gas_shift::solve(d, w, re_b, EPS);
        prop_assert!((gs.u_c_star - 1.0).abs() < 1e-5, "d*={} W*={}: {:?}", d, w, gs);
    }

    /// The closed-form solution satisfies Eqs. 3.1 and 3.3 to rounding, with U_c* > 0, U_b* ≥ 0.
    #[test]
    fn solution_satisfies_both_equations(
        d in 1e-3f64..1e3,
        w in 0.0f64..0.999_999,
        re_b in 1e-3f64..1e5,
        eps in 0.05f64..0.95,
    ) {
        let gs = gas_shift::solve(d, w, re_b, eps);
        prop_assert!(gs.u_c_star > 0.0 && gs.u_b_star >= 0.0, "{:?}", gs);
        let res = gs.residuals(d, w, re_b, eps);
        prop_assert!(res.continuity.abs() < 1e-12, "{:?} {:?}", res, gs);
        prop_assert!(res.pressure.abs() < 1e-12, "{:?} {:?}", res, gs);
    }

    /// Section 4: Δρ*_NB decreases monotonically with d* (for a finite cluster, W* > 0).
    #[test]
    fn neutral_buoyancy_decreases_with_d_star(
        d1 in 0.05f64..20.0,
        ratio in 1.001f64..3.0,
        w in 0.01f64..0.99,
    ) {
        let p = ModelInputs::paper();
        let d2 = d1 * ratio;
        let nb1 = p.delta_rho_nb(d1, w).unwrap();
        let nb2 = p.delta_rho_nb(d2, w).unwrap();
        prop_assert!(nb2 < nb1, "W*={}: NB({})={} NB({})={}", w, d1, nb1, d2, nb2);
    }

    /// Section 3: gas is drawn into the cluster (U_c* > 1) exactly when its particles are coarser.
    #[test]
    fn gas_drawn_in_exactly_for_coarser_particles(
        d in prop_oneof![1e-3f64..0.999_999, 1.000_001f64..1e3],
        w in 0.0f64..0.99,
        re_b in 1e-2f64..1e4,
    ) {
        let gs = gas_shift::solve(d, w, re_b, EPS);
        prop_assert_eq!(gs.u_c_star > 1.0, d > 1.0, "d*={} W*={}: {:?}", d, w, gs);
        if w > 0.0 {
            // Continuity (Eq. 3.1): the bulk loses what the cluster gains.
            prop_assert_eq!(gs.u_b_star < 1.0, d > 1.0, "d*={} W*={}: {:?}", d, w, gs);
        } else {
            prop_assert_eq!(gs.u_b_star, 1.0);
        }
    }
}
