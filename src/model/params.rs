//! Model parameters, their validation, and the thesis's presets.

use std::f64::consts::PI;

/// A parameter that failed validation, named by its API field
/// (`body_mass`, `hip_torque.gain`, `initial.speed`, …).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ParamError {
    /// The API field name, dotted for nested fields.
    pub field: &'static str,
    /// What is wrong, in words.
    pub message: String,
}

impl ParamError {
    pub(crate) fn new(field: &'static str, message: impl Into<String>) -> Self {
        ParamError {
            field,
            message: message.into(),
        }
    }
}

/// The hip-torque law acting during stance.
///
/// A new law (a torque profile over stance, say) is one more variant here plus
/// its arm in [`HipTorque::torque`] and [`HipTorque::rate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HipTorque {
    /// Constant torque `τ = τ₀` (N·m), chapters 4 and 5 (τ₀ = 300 in Table 4.1,
    /// 250 in Table 5.1).
    Constant {
        /// `τ₀` (N·m). Any finite value.
        torque: f64,
    },
    /// Velocity feedback `τ = g_τ (v_t − ẋ)`, Eq. (3.12), chapters 6 and 7,
    /// evaluated continuously during stance.
    VelocityFeedback {
        /// Gain `g_τ` (N·s); 1100 in chapter 6. Any finite value.
        gain: f64,
        /// Target forward speed `v_t` (m/s), > 0; 3 in chapters 6 and 7.
        target_speed: f64,
    },
}

impl HipTorque {
    /// The torque (N·m) at horizontal body velocity `vx` (m/s).
    #[inline]
    pub fn torque(&self, vx: f64) -> f64 {
        match *self {
            HipTorque::Constant { torque } => torque,
            HipTorque::VelocityFeedback { gain, target_speed } => gain * (target_speed - vx),
        }
    }

    /// The torque's time derivative (N·m/s) given the horizontal acceleration `ax`.
    #[inline]
    pub fn rate(&self, ax: f64) -> f64 {
        match *self {
            HipTorque::Constant { .. } => 0.0,
            HipTorque::VelocityFeedback { gain, .. } => -gain * ax,
        }
    }
}

/// The parameters of the double-mass hip-actuated SLIP (MODEL.md, Eqs. 3.1–3.12).
/// SI units; the touchdown angle in radians (the API takes degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Body mass `m` (kg), > 0. Default 78.8 (Table 6.1). Eqs. (3.8), (3.9).
    pub body_mass: f64,
    /// Load mass `M` (kg), ≥ 0; 0 is the lumped single-mass model (no suspension).
    /// Default 15. Eq. (3.10) with erratum E1.
    pub load_mass: f64,
    /// Leg stiffness `k` (N/m), ≥ 0. Default 14500 (Table 6.1). Eq. (3.4).
    pub leg_stiffness: f64,
    /// Leg damping `c` (N·s/m), ≥ 0. Default 950 (Table 6.1). Eq. (3.4).
    pub leg_damping: f64,
    /// Leg rest length `l₀` (m), > 0. Default 1. Eqs. (3.1), (3.4).
    pub leg_length: f64,
    /// Touchdown angle `β` (rad) from the forward horizontal, in (0, π/2).
    /// Default 65° (Table 6.1). Touchdown event, chapter 3.
    pub touchdown_angle: f64,
    /// Suspension stiffness `K` (N/m), ≥ 0. Default 525 (Table 7.2). Eq. (3.5).
    pub suspension_stiffness: f64,
    /// Suspension damping `B` (N·s/m), ≥ 0. Default 1.77 (Table 7.2). Eq. (3.5).
    pub suspension_damping: f64,
    /// Gravity `g` (m/s²), > 0. Default 9.81.
    pub gravity: f64,
    /// The hip torque law. Default velocity feedback, `g_τ = 1100`, `v_t = 3`.
    pub hip_torque: HipTorque,
}

impl Default for Params {
    fn default() -> Self {
        Preset::KramPoles.params()
    }
}

fn finite(field: &'static str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(field, "must be a finite number"))
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), ParamError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be > 0, got {v}")))
    }
}

fn non_negative(field: &'static str, v: f64) -> Result<(), ParamError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be ≥ 0, got {v}")))
    }
}

impl Params {
    /// Checks every field; the first failure names its field.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("body_mass", self.body_mass)?;
        non_negative("load_mass", self.load_mass)?;
        non_negative("leg_stiffness", self.leg_stiffness)?;
        non_negative("leg_damping", self.leg_damping)?;
        positive("leg_length", self.leg_length)?;
        finite("touchdown_angle_deg", self.touchdown_angle)?;
        if self.touchdown_angle <= 0.0 || self.touchdown_angle >= PI / 2.0 {
            return Err(ParamError::new(
                "touchdown_angle_deg",
                format!(
                    "must be in (0, 90) degrees, got {}",
                    self.touchdown_angle.to_degrees()
                ),
            ));
        }
        non_negative("suspension_stiffness", self.suspension_stiffness)?;
        non_negative("suspension_damping", self.suspension_damping)?;
        positive("gravity", self.gravity)?;
        match self.hip_torque {
            HipTorque::Constant { torque } => finite("hip_torque.torque", torque)?,
            HipTorque::VelocityFeedback { gain, target_speed } => {
                finite("hip_torque.gain", gain)?;
                positive("hip_torque.target_speed", target_speed)?;
            }
        }
        Ok(())
    }

    /// The numeric fields that can be swept or continued, by API name.
    pub const FIELDS: [&'static str; 12] = [
        "body_mass",
        "load_mass",
        "leg_stiffness",
        "leg_damping",
        "leg_length",
        "touchdown_angle_deg",
        "suspension_stiffness",
        "suspension_damping",
        "gravity",
        "hip_torque.torque",
        "hip_torque.gain",
        "hip_torque.target_speed",
    ];

    /// A numeric field by API name (degrees for `touchdown_angle_deg`).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "body_mass" => self.body_mass,
            "load_mass" => self.load_mass,
            "leg_stiffness" => self.leg_stiffness,
            "leg_damping" => self.leg_damping,
            "leg_length" => self.leg_length,
            "touchdown_angle_deg" => self.touchdown_angle.to_degrees(),
            "suspension_stiffness" => self.suspension_stiffness,
            "suspension_damping" => self.suspension_damping,
            "gravity" => self.gravity,
            "hip_torque.torque" => match self.hip_torque {
                HipTorque::Constant { torque } => torque,
                _ => return None,
            },
            "hip_torque.gain" => match self.hip_torque {
                HipTorque::VelocityFeedback { gain, .. } => gain,
                _ => return None,
            },
            "hip_torque.target_speed" => match self.hip_torque {
                HipTorque::VelocityFeedback { target_speed, .. } => target_speed,
                _ => return None,
            },
            _ => return None,
        })
    }

    /// Sets a numeric field by API name and validates the result. A torque field
    /// of the other law is an error naming the field.
    pub fn with(&self, name: &str, v: f64) -> Result<Params, ParamError> {
        let mut p = *self;
        let bad_law = |field: &'static str| {
            ParamError::new(field, "does not belong to the model's hip-torque law")
        };
        match name {
            "body_mass" => p.body_mass = v,
            "load_mass" => p.load_mass = v,
            "leg_stiffness" => p.leg_stiffness = v,
            "leg_damping" => p.leg_damping = v,
            "leg_length" => p.leg_length = v,
            "touchdown_angle_deg" => p.touchdown_angle = radians_in_open(v, 0.0, 90.0),
            "suspension_stiffness" => p.suspension_stiffness = v,
            "suspension_damping" => p.suspension_damping = v,
            "gravity" => p.gravity = v,
            "hip_torque.torque" => match &mut p.hip_torque {
                HipTorque::Constant { torque } => *torque = v,
                _ => return Err(bad_law("hip_torque.torque")),
            },
            "hip_torque.gain" => match &mut p.hip_torque {
                HipTorque::VelocityFeedback { gain, .. } => *gain = v,
                _ => return Err(bad_law("hip_torque.gain")),
            },
            "hip_torque.target_speed" => match &mut p.hip_torque {
                HipTorque::VelocityFeedback { target_speed, .. } => *target_speed = v,
                _ => return Err(bad_law("hip_torque.target_speed")),
            },
            _ => {
                return Err(ParamError::new(
                    "parameter",
                    format!("unknown model field {name:?}"),
                ))
            }
        }
        p.validate()?;
        Ok(p)
    }

    /// Whether this is the conservative limit (`τ = 0` constant, `c = 0`, and
    /// `B = 0` or no load): energy is conserved and one multiplier is exactly 1.
    pub fn conservative(&self) -> bool {
        matches!(self.hip_torque, HipTorque::Constant { torque } if torque == 0.0)
            && self.leg_damping == 0.0
            && (self.single_mass() || self.suspension_damping == 0.0)
    }

    /// Whether this is the lumped single-mass model (`M = 0`).
    pub fn single_mass(&self) -> bool {
        self.load_mass == 0.0
    }

    /// Height of the body at touchdown, `l₀ sin β` (m).
    pub fn touchdown_height(&self) -> f64 {
        self.leg_length * self.touchdown_angle.sin()
    }

    /// Static stretch of the suspension `M g / K` (m); 0 when `K = 0` (no
    /// equilibrium exists: the load then starts level with the body).
    pub fn static_stretch(&self) -> f64 {
        if self.suspension_stiffness > 0.0 {
            self.load_mass * self.gravity / self.suspension_stiffness
        } else {
            0.0
        }
    }
}

/// The thesis's parameter tables (MODEL.md, "Presets").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Tables 6.1, 7.1, 7.2: Kram's runner with compliant PVC poles, velocity feedback.
    KramPoles,
    /// Table 4.1: constant torque 300 N·m, B = 100, K swept (default 5330, the
    /// linear-resonance estimate of Eq. 4.5).
    Ch4Energetics,
    /// Chapter 4.2.1: the "rigid" load, K = 500000, B = 5450.
    Ch4Rigid,
    /// Table 5.1: constant torque 250 N·m; K = 500, B = 25 as in Figure 5.1.
    Ch5Stability,
}

impl Preset {
    /// Every preset, in API order.
    pub const ALL: [Preset; 4] = [
        Preset::KramPoles,
        Preset::Ch4Energetics,
        Preset::Ch4Rigid,
        Preset::Ch5Stability,
    ];

    /// The API name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::KramPoles => "kram-poles",
            Preset::Ch4Energetics => "ch4-energetics",
            Preset::Ch4Rigid => "ch4-rigid",
            Preset::Ch5Stability => "ch5-stability",
        }
    }

    /// Looks a preset up by its API name.
    pub fn from_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Where in the thesis it comes from.
    pub fn source(self) -> &'static str {
        match self {
            Preset::KramPoles => "Tables 6.1, 7.1, 7.2 (chapters 6 and 7)",
            Preset::Ch4Energetics => "Table 4.1 (chapter 4)",
            Preset::Ch4Rigid => "Chapter 4.2.1, rigidly attached load",
            Preset::Ch5Stability => "Table 5.1 and Figure 5.1 (chapter 5)",
        }
    }

    /// The parameters.
    pub fn params(self) -> Params {
        let deg = PI / 180.0;
        match self {
            Preset::KramPoles => Params {
                body_mass: 78.8,
                load_mass: 15.0,
                leg_stiffness: 14500.0,
                leg_damping: 950.0,
                leg_length: 1.0,
                touchdown_angle: 65.0 * deg,
                suspension_stiffness: 525.0,
                suspension_damping: 1.77,
                gravity: 9.81,
                hip_torque: HipTorque::VelocityFeedback {
                    gain: 1100.0,
                    target_speed: 3.0,
                },
            },
            Preset::Ch4Energetics => Params {
                body_mass: 70.0,
                load_mass: 15.0,
                leg_stiffness: 13705.0,
                leg_damping: 945.0,
                leg_length: 1.0,
                touchdown_angle: 65.0 * deg,
                suspension_stiffness: 5330.0,
                suspension_damping: 100.0,
                gravity: 9.81,
                hip_torque: HipTorque::Constant { torque: 300.0 },
            },
            Preset::Ch4Rigid => Params {
                suspension_stiffness: 500_000.0,
                suspension_damping: 5450.0,
                ..Preset::Ch4Energetics.params()
            },
            Preset::Ch5Stability => Params {
                body_mass: 70.0,
                load_mass: 15.0,
                leg_stiffness: 14500.0,
                leg_damping: 950.0,
                leg_length: 1.0,
                touchdown_angle: 65.0 * deg,
                suspension_stiffness: 500.0,
                suspension_damping: 25.0,
                gravity: 9.81,
                hip_torque: HipTorque::Constant { torque: 250.0 },
            },
        }
    }
}

/// A touchdown state on the Poincaré section `y = l₀ sin β` (MODEL.md, "Return map").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touchdown {
    /// Body speed `v` (m/s), > 0.
    pub speed: f64,
    /// Velocity angle `δ` below the horizontal (rad), in (−π/2, π/2).
    pub angle: f64,
    /// Load height `y_u` (m); `None` = static equilibrium `l₀ sin β − M g / K`.
    pub load_height: Option<f64>,
    /// Load velocity `ẏ_u` (m/s); `None` = moving with the body.
    pub load_velocity: Option<f64>,
}

impl Touchdown {
    /// Chapter 4.1: `v₀ = 3` m/s at `δ₀ = 10.6°`, load at static equilibrium.
    pub fn chapter4() -> Self {
        Touchdown {
            speed: 3.0,
            angle: 10.6f64.to_radians(),
            load_height: None,
            load_velocity: None,
        }
    }

    /// Validates against the model (fields named as in the API's `initial`).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("initial.speed", self.speed)?;
        finite("initial.angle_deg", self.angle)?;
        if self.angle.abs() >= PI / 2.0 {
            return Err(ParamError::new(
                "initial.angle_deg",
                "must be in (-90, 90) degrees",
            ));
        }
        if let Some(h) = self.load_height {
            finite("initial.load_height", h)?;
        }
        if let Some(v) = self.load_velocity {
            finite("initial.load_velocity", v)?;
        }
        Ok(())
    }

    /// The section coordinates `[v, δ, y_u, ẏ_u]` with defaults resolved.
    pub fn resolve(&self, p: &Params) -> [f64; 4] {
        let y0 = p.touchdown_height();
        let vy = -self.speed * self.angle.sin();
        if p.single_mass() {
            return [self.speed, self.angle, y0, vy];
        }
        [
            self.speed,
            self.angle,
            self.load_height.unwrap_or(y0 - p.static_stretch()),
            self.load_velocity.unwrap_or(vy),
        ]
    }

    /// From section coordinates.
    pub fn from_section(z: [f64; 4], single_mass: bool) -> Self {
        Touchdown {
            speed: z[0],
            angle: z[1],
            load_height: (!single_mass).then_some(z[2]),
            load_velocity: (!single_mass).then_some(z[3]),
        }
    }
}

/// Degrees to radians, keeping an angle that lies strictly inside `(lo_deg, hi_deg)`
/// strictly inside the interval in radians too: `5e-324°` underflows to 0 rad and
/// `89.99999999999999°` may round up to π/2, either of which validation would then
/// reject although the degree value was valid. Angles outside the interval convert
/// plainly (and are rejected by validation).
pub fn radians_in_open(deg: f64, lo_deg: f64, hi_deg: f64) -> f64 {
    let r = deg.to_radians();
    if deg > lo_deg && deg < hi_deg {
        let (lo, hi) = (lo_deg.to_radians(), hi_deg.to_radians());
        r.clamp(lo.next_up(), hi.next_down())
    } else {
        r
    }
}
