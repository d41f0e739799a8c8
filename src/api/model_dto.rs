//! The `model` and `initial` objects of the API and their conversion to the core.

use crate::model::params::radians_in_open;
use crate::model::{HipTorque, ParamError, Params, Preset, Touchdown};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A preset name (MODEL.md, "Presets").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
pub enum PresetName {
    /// Tables 6.1, 7.1, 7.2: 78.8 kg runner, 15 kg load on compliant poles, velocity feedback.
    #[default]
    #[serde(rename = "kram-poles")]
    KramPoles,
    /// Table 4.1: 70 kg + 15 kg, constant torque 300 N·m, B = 100 N·s/m.
    #[serde(rename = "ch4-energetics")]
    Ch4Energetics,
    /// Chapter 4.2.1: rigid load, K = 500000 N/m, B = 5450 N·s/m.
    #[serde(rename = "ch4-rigid")]
    Ch4Rigid,
    /// Table 5.1: constant torque 250 N·m, K = 500 N/m, B = 25 N·s/m.
    #[serde(rename = "ch5-stability")]
    Ch5Stability,
}

impl PresetName {
    pub fn preset(self) -> Preset {
        match self {
            PresetName::KramPoles => Preset::KramPoles,
            PresetName::Ch4Energetics => Preset::Ch4Energetics,
            PresetName::Ch4Rigid => Preset::Ch4Rigid,
            PresetName::Ch5Stability => Preset::Ch5Stability,
        }
    }
    pub fn from_preset(p: Preset) -> Self {
        match p {
            Preset::KramPoles => PresetName::KramPoles,
            Preset::Ch4Energetics => PresetName::Ch4Energetics,
            Preset::Ch4Rigid => PresetName::Ch4Rigid,
            Preset::Ch5Stability => PresetName::Ch5Stability,
        }
    }
}

/// The hip torque law. `{"law": "constant", "torque": 250}` or
/// `{"law": "velocity_feedback", "gain": 1100, "target_speed": 3.0}`; unset numbers
/// come from the preset when its law is the same, else from these defaults:
/// torque 250 N·m, gain 1100 N·s, target speed 3 m/s.
///
/// (Its schema is written by hand below: the derived one lacks
/// `additionalProperties: false` on the variants, which the server enforces.)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum HipTorqueDto {
    /// Constant torque τ (N·m) during stance (chapters 4, 5).
    Constant {
        /// τ (N·m), finite.
        torque: Option<f64>,
    },
    /// τ = g_τ (v_t − ẋ), Eq. (3.12) (chapters 6, 7).
    VelocityFeedback {
        /// g_τ (N·s), finite.
        gain: Option<f64>,
        /// v_t (m/s), > 0.
        target_speed: Option<f64>,
    },
}

impl utoipa::PartialSchema for HipTorqueDto {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{
            AdditionalProperties, ObjectBuilder, OneOfBuilder, SchemaType, Type,
        };
        use utoipa::openapi::{KnownFormat, SchemaFormat};
        let number = |doc: &str| {
            ObjectBuilder::new()
                .schema_type(SchemaType::from_iter([Type::Number, Type::Null]))
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
                .description(Some(doc))
        };
        let law = |name: &str| {
            ObjectBuilder::new()
                .schema_type(SchemaType::Type(Type::String))
                .enum_values(Some([name]))
        };
        let closed = || {
            Some(AdditionalProperties::<utoipa::openapi::Schema>::FreeForm(
                false,
            ))
        };
        OneOfBuilder::new()
            .item(
                ObjectBuilder::new()
                    .description(Some(
                        "Constant torque τ (N·m) during stance (chapters 4, 5).",
                    ))
                    .property("law", law("constant"))
                    .required("law")
                    .property("torque", number("τ (N·m), finite."))
                    .additional_properties(closed()),
            )
            .item(
                ObjectBuilder::new()
                    .description(Some("τ = g_τ (v_t − ẋ), Eq. (3.12) (chapters 6, 7)."))
                    .property("law", law("velocity_feedback"))
                    .required("law")
                    .property("gain", number("g_τ (N·s), finite."))
                    .property(
                        "target_speed",
                        number("v_t (m/s), > 0.").exclusive_minimum(Some(0.0)),
                    )
                    .additional_properties(closed()),
            )
            .description(Some(
                "The hip torque law. `{\"law\": \"constant\", \"torque\": 250}` or \
                 `{\"law\": \"velocity_feedback\", \"gain\": 1100, \"target_speed\": 3.0}`; \
                 unset numbers come from the preset when its law is the same, else from these \
                 defaults: torque 250 N·m, gain 1100 N·s, target speed 3 m/s.",
            ))
            .into()
    }
}

impl utoipa::ToSchema for HipTorqueDto {}

/// The model. All fields optional; unset fields come from the preset.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelDto {
    /// Preset the unset fields come from. Default `kram-poles`.
    pub preset: Option<PresetName>,
    /// Body mass m (kg), > 0.
    #[schema(example = 78.8, exclusive_minimum = 0.0)]
    pub body_mass: Option<f64>,
    /// Load mass M (kg), ≥ 0; 0 is the lumped single-mass model (no suspension).
    #[schema(minimum = 0.0)]
    pub load_mass: Option<f64>,
    /// Leg stiffness k (N/m), ≥ 0.
    #[schema(minimum = 0.0)]
    pub leg_stiffness: Option<f64>,
    /// Leg damping c (N·s/m), ≥ 0.
    #[schema(minimum = 0.0)]
    pub leg_damping: Option<f64>,
    /// Leg rest length l₀ (m), > 0.
    #[schema(exclusive_minimum = 0.0)]
    pub leg_length: Option<f64>,
    /// Touchdown angle β (degrees from the forward horizontal), in (0, 90).
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 90.0)]
    pub touchdown_angle_deg: Option<f64>,
    /// Suspension stiffness K (N/m), ≥ 0.
    #[schema(minimum = 0.0)]
    pub suspension_stiffness: Option<f64>,
    /// Suspension damping B (N·s/m), ≥ 0.
    #[schema(minimum = 0.0)]
    pub suspension_damping: Option<f64>,
    /// Gravity g (m/s²), > 0. Default 9.81.
    #[schema(exclusive_minimum = 0.0)]
    pub gravity: Option<f64>,
    /// Hip torque law.
    pub hip_torque: Option<HipTorqueDto>,
}

impl ModelDto {
    /// Resolves against the preset and validates.
    pub fn to_params(&self) -> Result<Params, ParamError> {
        let base = self.preset.unwrap_or_default().preset().params();
        let hip_torque = match (self.hip_torque, base.hip_torque) {
            (None, h) => h,
            (Some(HipTorqueDto::Constant { torque }), HipTorque::Constant { torque: t0 }) => {
                HipTorque::Constant {
                    torque: torque.unwrap_or(t0),
                }
            }
            (Some(HipTorqueDto::Constant { torque }), _) => HipTorque::Constant {
                torque: torque.unwrap_or(250.0),
            },
            (
                Some(HipTorqueDto::VelocityFeedback { gain, target_speed }),
                HipTorque::VelocityFeedback {
                    gain: g0,
                    target_speed: v0,
                },
            ) => HipTorque::VelocityFeedback {
                gain: gain.unwrap_or(g0),
                target_speed: target_speed.unwrap_or(v0),
            },
            (Some(HipTorqueDto::VelocityFeedback { gain, target_speed }), _) => {
                HipTorque::VelocityFeedback {
                    gain: gain.unwrap_or(1100.0),
                    target_speed: target_speed.unwrap_or(3.0),
                }
            }
        };
        let p = Params {
            body_mass: self.body_mass.unwrap_or(base.body_mass),
            load_mass: self.load_mass.unwrap_or(base.load_mass),
            leg_stiffness: self.leg_stiffness.unwrap_or(base.leg_stiffness),
            leg_damping: self.leg_damping.unwrap_or(base.leg_damping),
            leg_length: self.leg_length.unwrap_or(base.leg_length),
            touchdown_angle: self
                .touchdown_angle_deg
                .map(|d| radians_in_open(d, 0.0, 90.0))
                .unwrap_or(base.touchdown_angle),
            suspension_stiffness: self
                .suspension_stiffness
                .unwrap_or(base.suspension_stiffness),
            suspension_damping: self.suspension_damping.unwrap_or(base.suspension_damping),
            gravity: self.gravity.unwrap_or(base.gravity),
            hip_torque,
        };
        p.validate()?;
        Ok(p)
    }

    /// The fully resolved model (every field set), for the echoed request.
    pub fn resolved(&self, p: &Params) -> ModelDto {
        ModelDto {
            preset: Some(self.preset.unwrap_or_default()),
            body_mass: Some(p.body_mass),
            load_mass: Some(p.load_mass),
            leg_stiffness: Some(p.leg_stiffness),
            leg_damping: Some(p.leg_damping),
            leg_length: Some(p.leg_length),
            touchdown_angle_deg: Some(round_deg(p.touchdown_angle)),
            suspension_stiffness: Some(p.suspension_stiffness),
            suspension_damping: Some(p.suspension_damping),
            gravity: Some(p.gravity),
            hip_torque: Some(match p.hip_torque {
                HipTorque::Constant { torque } => HipTorqueDto::Constant {
                    torque: Some(torque),
                },
                HipTorque::VelocityFeedback { gain, target_speed } => {
                    HipTorqueDto::VelocityFeedback {
                        gain: Some(gain),
                        target_speed: Some(target_speed),
                    }
                }
            }),
        }
    }
}

/// Degrees from radians, cleaned of the round trip's last-bit noise.
pub fn round_deg(rad: f64) -> f64 {
    let d = rad.to_degrees();
    let r = (d * 1e12).round() / 1e12;
    if (r - d).abs() < 1e-9 {
        r
    } else {
        d
    }
}

/// The first touchdown. Null load fields mean static equilibrium, moving with the body.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct InitialDto {
    /// Body speed v (m/s), > 0. Default 3.
    #[schema(exclusive_minimum = 0.0)]
    pub speed: Option<f64>,
    /// Velocity angle δ below the horizontal (degrees), in (−90, 90). Default 10.6.
    #[schema(exclusive_minimum = -90.0, exclusive_maximum = 90.0)]
    pub angle_deg: Option<f64>,
    /// Load height y_u (m). Default: static equilibrium l₀ sin β − M g / K.
    pub load_height: Option<f64>,
    /// Load velocity ẏ_u (m/s). Default: the body's vertical velocity.
    pub load_velocity: Option<f64>,
}

impl InitialDto {
    /// The core touchdown, validated.
    pub fn to_touchdown(&self) -> Result<Touchdown, ParamError> {
        let d = Touchdown::chapter4();
        let td = Touchdown {
            speed: self.speed.unwrap_or(d.speed),
            angle: self
                .angle_deg
                .map(|a| radians_in_open(a, -90.0, 90.0))
                .unwrap_or(d.angle),
            load_height: self.load_height,
            load_velocity: self.load_velocity,
        };
        td.validate()?;
        Ok(td)
    }
    /// Resolved (defaults filled, load fields as resolved; null for the single-mass model).
    pub fn resolved(&self, p: &Params, td: &Touchdown) -> InitialDto {
        let z = td.resolve(p);
        TouchdownDto::from_section(z, p.single_mass()).into_initial()
    }
}

/// A touchdown state `{speed, angle_deg, load_height, load_velocity}` (load fields
/// null for the single-mass model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TouchdownDto {
    /// v (m/s).
    pub speed: f64,
    /// δ below the horizontal (degrees).
    pub angle_deg: f64,
    /// y_u (m).
    pub load_height: Option<f64>,
    /// ẏ_u (m/s).
    pub load_velocity: Option<f64>,
}

impl TouchdownDto {
    pub fn from_section(z: [f64; 4], single_mass: bool) -> Self {
        TouchdownDto {
            speed: z[0],
            angle_deg: z[1].to_degrees(),
            load_height: (!single_mass).then_some(z[2]),
            load_velocity: (!single_mass).then_some(z[3]),
        }
    }
    fn into_initial(self) -> InitialDto {
        InitialDto {
            speed: Some(self.speed),
            angle_deg: Some(round_deg(self.angle_deg.to_radians())),
            load_height: self.load_height,
            load_velocity: self.load_velocity,
        }
    }
}
