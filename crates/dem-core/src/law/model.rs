//! [`ContactLawModel`]: the workspace's contact laws as one value a configuration names.

use super::{
    ContactGeometry, ContactHistory, ContactLaw, ContactOutput, LinearSpring,
    RollingResistanceLinear, Stiffness,
};
use crate::Error;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One of the workspace's contact laws, chosen by a configuration: the same pattern as
/// undrained-biot's `FluidModel`. It is itself a [`ContactLaw`] (each call goes to the law
/// it holds: one predictable branch per contact), so a world, a boundary and a test built
/// on it run whichever law the file names. A law of one's own implements [`ContactLaw`]
/// and is used directly as the world's law type; this enum is for the laws a TOML or JSON
/// file can name.
///
/// Serde: a law is tagged by `model` (`"rolling_resistance"` or `"linear_spring"`) beside
/// its fields. The rolling-resistance law, the default, is written as its fields alone, as
/// before the enum existed, and read with or without the tag; so the samples saved with it
/// read back, and their file names in a sample cache (hashes of the text) stay the same.
///
/// ```
/// use dem_core::law::{ContactLaw, ContactLawModel, LinearSpring, RollingResistanceLinear};
///
/// let paper: ContactLawModel = serde_json::from_str(
///     r#"{"e_mod": 4.5e8, "kn_ks": 1.5, "mu": 0.6, "mu_r": 0.38, "contact_radius": "SumOfRadii"}"#,
/// )?;
/// assert_eq!(paper, ContactLawModel::from(RollingResistanceLinear::default()));
/// let hooke: ContactLawModel = serde_json::from_str(
///     r#"{"model": "linear_spring", "k_n": 1e6, "k_t": 2.857e5, "mu": 0.5, "mu_r": 0.0,
///         "gamma_n": 0.0, "gamma_t": 0.0}"#,
/// )?;
/// let _ = LinearSpring::liggghts_benchmark();
/// assert_eq!(hooke.friction(), 0.5);
/// assert_eq!(hooke.stiffness(1e-3, 1e-3).normal, 1e6);
/// // Written back in the same forms.
/// assert!(!serde_json::to_string(&paper)?.contains("model"));
/// assert!(serde_json::to_string(&hooke)?.starts_with(r#"{"model":"linear_spring""#));
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLawModel {
    /// The paper's law (Appendix A): [`RollingResistanceLinear`].
    RollingResistance(RollingResistanceLinear),
    /// Constant stiffnesses with viscous damping (LIGGGHTS `hooke/stiffness`):
    /// [`LinearSpring`].
    LinearSpring(LinearSpring),
}

impl Default for ContactLawModel {
    /// The paper's law with Table 1's parameters.
    fn default() -> Self {
        ContactLawModel::RollingResistance(RollingResistanceLinear::default())
    }
}

impl From<RollingResistanceLinear> for ContactLawModel {
    fn from(law: RollingResistanceLinear) -> Self {
        ContactLawModel::RollingResistance(law)
    }
}

impl From<LinearSpring> for ContactLawModel {
    fn from(law: LinearSpring) -> Self {
        ContactLawModel::LinearSpring(law)
    }
}

impl ContactLawModel {
    /// Sliding friction coefficient mu \[-\].
    pub fn friction(&self) -> f64 {
        match self {
            ContactLawModel::RollingResistance(l) => l.mu,
            ContactLawModel::LinearSpring(l) => l.mu,
        }
    }

    /// Rolling friction coefficient mu_r \[-\] (0: no rolling resistance).
    pub fn rolling_friction(&self) -> f64 {
        match self {
            ContactLawModel::RollingResistance(l) => l.mu_r,
            ContactLawModel::LinearSpring(l) => l.mu_r,
        }
    }

    /// The same law with sliding friction `mu` \[-\] (e.g. a preparation's lowered one).
    pub fn with_friction(mut self, mu: f64) -> Self {
        match &mut self {
            ContactLawModel::RollingResistance(l) => l.mu = mu,
            ContactLawModel::LinearSpring(l) => l.mu = mu,
        }
        self
    }

    /// The same law with rolling friction `mu_r` \[-\] (0 switches rolling resistance off).
    pub fn with_rolling_friction(mut self, mu_r: f64) -> Self {
        match &mut self {
            ContactLawModel::RollingResistance(l) => l.mu_r = mu_r,
            ContactLawModel::LinearSpring(l) => l.mu_r = mu_r,
        }
        self
    }
}

impl ContactLaw for ContactLawModel {
    #[inline(always)]
    fn contact(&self, geom: &ContactGeometry, history: &mut ContactHistory) -> ContactOutput {
        match self {
            ContactLawModel::RollingResistance(l) => l.contact(geom, history),
            ContactLawModel::LinearSpring(l) => l.contact(geom, history),
        }
    }

    #[inline(always)]
    fn carry_history(&self, geom: &ContactGeometry, history: &mut ContactHistory) {
        match self {
            ContactLawModel::RollingResistance(l) => l.carry_history(geom, history),
            ContactLawModel::LinearSpring(l) => l.carry_history(geom, history),
        }
    }

    #[inline(always)]
    fn contact_carried(
        &self,
        geom: &ContactGeometry,
        history: &mut ContactHistory,
    ) -> ContactOutput {
        match self {
            ContactLawModel::RollingResistance(l) => l.contact_carried(geom, history),
            ContactLawModel::LinearSpring(l) => l.contact_carried(geom, history),
        }
    }

    fn surface_law(&self, mu: f64) -> Self {
        match self {
            ContactLawModel::RollingResistance(l) => l.surface_law(mu).into(),
            ContactLawModel::LinearSpring(l) => l.surface_law(mu).into(),
        }
    }

    fn carries_history(&self) -> bool {
        match self {
            ContactLawModel::RollingResistance(l) => l.carries_history(),
            ContactLawModel::LinearSpring(l) => l.carries_history(),
        }
    }

    #[inline(always)]
    fn stiffness(&self, r1: f64, r2: f64) -> Stiffness {
        match self {
            ContactLawModel::RollingResistance(l) => l.stiffness(r1, r2),
            ContactLawModel::LinearSpring(l) => l.stiffness(r1, r2),
        }
    }

    fn stored_energy(&self, r1: f64, r2: f64, overlap: f64, history: &ContactHistory) -> f64 {
        match self {
            ContactLawModel::RollingResistance(l) => l.stored_energy(r1, r2, overlap, history),
            ContactLawModel::LinearSpring(l) => l.stored_energy(r1, r2, overlap, history),
        }
    }

    fn validate(&self) -> Result<(), Error> {
        match self {
            ContactLawModel::RollingResistance(l) => l.validate(),
            ContactLawModel::LinearSpring(l) => l.validate(),
        }
    }
}

/// The tagged form, read and written.
#[derive(Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
enum Tagged {
    RollingResistance(RollingResistanceLinear),
    LinearSpring(LinearSpring),
}

/// What a file may hold: the tagged form, or the rolling-resistance law's fields alone.
#[derive(Deserialize)]
#[serde(
    untagged,
    expecting = "a contact law: `model = \"linear_spring\"` with k_n, k_t, mu, mu_r, gamma_n, gamma_t; or `model = \"rolling_resistance\"` (or no model) with e_mod, kn_ks, mu, mu_r, contact_radius"
)]
enum Stored {
    Tagged(Tagged),
    Plain(RollingResistanceLinear),
}

impl Serialize for ContactLawModel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            ContactLawModel::RollingResistance(l) => l.serialize(s),
            ContactLawModel::LinearSpring(l) => Tagged::LinearSpring(l).serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ContactLawModel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match Stored::deserialize(d)? {
            Stored::Tagged(Tagged::RollingResistance(l)) | Stored::Plain(l) => l.into(),
            Stored::Tagged(Tagged::LinearSpring(l)) => l.into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_law_reads_back_to_the_same_bits_in_both_forms_and_an_unknown_model_is_refused() {
        let rr = ContactLawModel::from(RollingResistanceLinear {
            e_mod: 0.1 + 0.2,
            ..Default::default()
        });
        let ls = ContactLawModel::from(LinearSpring {
            gamma_n: 1.0 / 3.0,
            ..LinearSpring::liggghts_benchmark()
        });
        for law in [rr, ls] {
            let text = serde_json::to_string(&law).unwrap();
            assert_eq!(serde_json::from_str::<ContactLawModel>(&text).unwrap(), law);
        }
        // The old, untagged text of the rolling-resistance law and its tagged form.
        let plain = serde_json::to_string(&RollingResistanceLinear::default()).unwrap();
        let tagged = plain.replacen('{', r#"{"model":"rolling_resistance","#, 1);
        for t in [&plain, &tagged] {
            assert_eq!(
                serde_json::from_str::<ContactLawModel>(t).unwrap(),
                ContactLawModel::default()
            );
        }
        // A model this crate does not have is an error, not the default law.
        let other = plain.replacen('{', r#"{"model":"hertz_mindlin","#, 1);
        let e = serde_json::from_str::<ContactLawModel>(&other).unwrap_err();
        assert!(e.to_string().contains("a contact law"), "{e}");
        // A typo in a field is an error too.
        let typo = plain.replace("kn_ks", "kn_kz");
        assert!(serde_json::from_str::<ContactLawModel>(&typo).is_err());
    }

    #[test]
    fn the_enum_gives_the_bits_of_the_law_it_holds() {
        let g = ContactGeometry {
            normal: crate::Vec3::new(0.0, 0.0, 1.0),
            overlap: 1e-5,
            rel_velocity: crate::Vec3::new(1e-3, -2e-3, 5e-4),
            rel_rotation: crate::Vec3::new(1e-4, 2e-4, 0.0),
            mean_spin_normal: 1e-5,
            r1: 1e-3,
            r2: 1.5e-3,
            m_eff: 1e-5,
            dt: 1e-6,
        };
        for law in [
            ContactLawModel::from(RollingResistanceLinear::default()),
            ContactLawModel::from(LinearSpring::liggghts_benchmark()),
        ] {
            let (mut h1, mut h2) = (ContactHistory::default(), ContactHistory::default());
            let a = law.contact(&g, &mut h1);
            let b = match law {
                ContactLawModel::RollingResistance(l) => l.contact(&g, &mut h2),
                ContactLawModel::LinearSpring(l) => l.contact(&g, &mut h2),
            };
            assert_eq!(format!("{a:?}{h1:?}"), format!("{b:?}{h2:?}"));
            assert!(a.normal_force > 0.0);
        }
    }
}
