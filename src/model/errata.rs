//! The thesis's errata, as this project fixes them (MODEL.md). Documentation
//! only: each entry is cited (`E1` …) where the code applies it, and each has a
//! test named after it.
//!
//! * **E1** — Eq. (3.10) prints `ÿ_u = −F_V/m − g`; the load's acceleration
//!   divides by the load mass: `ÿ_u = −F_V/M − g`. With `/m` the load would not
//!   hang at `M g / K` below the body. Applied in `model::dynamics`; test
//!   `e1_load_acceleration_divides_by_load_mass`.
//! * **E2** — Eq. (3.7) prints `θ̇ = ẋ sin θ + ẏ cos θ`; the angular velocity of the
//!   leg is that divided by the leg length: `θ̇ = (ẋ sin θ + ẏ cos θ)/l`, so the hip
//!   power `P = τ θ̇` of Eq. (3.6) has units of watts. Applied in
//!   `model::dynamics::stance_forces`; test `e2_hip_power_divides_by_leg_length`.
//! * **E3** — Eq. (3.2) prints `θ = arctan(y/(x − f))`; the leg angle used by
//!   (3.8)–(3.11) is measured from the forward horizontal, `θ = atan2(y, f − x)`,
//!   so `cos θ = (f − x)/l`, `θ = β` at touchdown and 90° at mid-stance. Applied
//!   in `model::dynamics::stance_forces`; test `e3_leg_angle_is_beta_at_touchdown`.
//! * **E4** — Eqs. (7.3), (7.4) print `D = 0.31 t − 6.3` and `D = 0.11 t − 0.6`
//!   with diameter and wall swapped; the wall thickness in mm is
//!   `t = 0.31 D − 6.3` (Kao Zhu, D 30–46 mm) and `t = 0.11 D − 0.6` (Mao Zhu,
//!   D 45–86 mm). Applied in `pole::species`; test
//!   `e4_wall_thickness_grows_with_diameter`.
//! * **E5** — the text before Eqs. (7.11), (7.12) says the stiffness was
//!   "halved" for the mid-span support; the equations as printed,
//!   `L = (48 E I / K)^(1/3)` with `K_eff = 48 E I / L³` of (7.7), already
//!   describe the mid-span support and reproduce the thesis's regions (L_min ≈
//!   2.36 m at 30 mm for Kao Zhu). No halving is applied. Applied in
//!   `pole::beam`; test `e5_length_limits_use_k_eff_unhalved`.
