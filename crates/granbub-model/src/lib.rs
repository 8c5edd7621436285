//! # granbub-model
//!
//! The analytic model of granular bubbles and droplets of Metzger et al. (JFM 2022):
//!
//! * [`ergun`] — Ergun's pressure drop (Eq. 3.2) and k = 150(1 − ε)/1.75;
//! * [`fluidization`] — Archimedes number and minimum fluidization, Re_mf(Ar, ε) (Eq. 4.2);
//! * [`gas_shift`] — how much gas a cluster of width W* and size ratio d* draws in
//!   (U_c* > 1) or pushes out (U_c* < 1) (Eqs. 3.1, 3.3, App. A);
//! * [`neutral_buoyancy`] — the density ratio Δρ*_NB at which the cluster neither rises nor
//!   sinks (section 4, App. B);
//! * [`finite_cluster`] — the gas shift of a finite W_c × H_c cluster, the bed's steady gas flow
//!   solved in 2-D (Darcy-Forchheimer with Ergun's or Koch-Hill's resistance);
//! * [`koch_hill`] — the Koch-Hill drag correlation of the paper's simulations (F0, F3);
//! * [`regime`] — the five-regime map of section 5 (Fig. 4);
//! * [`inputs`] — [`ModelInputs`] (Re_b, Ar_b, ε) with validation, and the paper's defaults.
//!
//! No dependencies; everything is closed form but the finite-cluster model, a small
//! finite-volume solve.
//!
//! ```
//! use granbub_model::{ModelInputs, Regime, RegimeMap};
//!
//! // The paper's model inputs: ε = 0.4, Ar_b = 3.402e5, Re_b = Re_mf,b = 88.75.
//! let inputs = ModelInputs::paper();
//! assert!((inputs.re_b() - 88.75).abs() < 0.01);
//!
//! // Gas shift for a cluster 15 % of the bed wide with 1.5× larger particles (Fig. 2d).
//! let gs = inputs.gas_shift(1.5, 0.15)?;
//! assert!((gs.u_c_star - 1.2935).abs() < 1e-4);
//!
//! // Such a cluster is neutrally buoyant below the bulk density (Fig. 3b).
//! let nb = inputs.delta_rho_nb(1.5, 0.15)?;
//! assert!(nb < 1.0);
//!
//! // Regime map of Fig. 4.
//! let map = RegimeMap::new(inputs, 0.15, None)?;
//! assert_eq!(map.classify(2.0, 0.9)?, Regime::RisingFinger);
//! assert_eq!(map.classify(0.5, 1.1)?, Regime::DisintegratingBubble);
//! # Ok::<(), granbub_model::ModelError>(())
//! ```

#![warn(missing_docs)]

pub mod ergun;
pub mod error;
pub mod finite_cluster;
pub mod fluidization;
pub mod gas_shift;
pub mod inputs;
pub mod koch_hill;
pub mod neutral_buoyancy;
pub mod paper;
pub mod regime;

pub use error::{ModelError, Param};
pub use gas_shift::{GasShift, Residuals};
pub use inputs::{validity_warning, BedProperties, ModelInputs, ValidityWarning, PAPER_EPS};
pub use regime::{classify_with_limit, Column, ConeBand, Regime, RegimeMap};
