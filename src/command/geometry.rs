//! A note on the input of a run: a seven-DOF car whose CG distances give an implausible
//! wheelbase or load split, where they were not both chosen on purpose.

use crate::engine::batch::InstanceSpec;
use crate::model::ModelKind;
use crate::params::Param;

/// Plausible seven-DOF geometry: the wheelbase [m] and the front axle's share of the static
/// load (b / (a + b)).
const WHEELBASE: (f64, f64) = (2.0, 3.5);
const FRONT_SHARE: (f64, f64) = (0.35, 0.65);

/// A note when a full car's CG distances give an implausible wheelbase or load split and were
/// not both chosen explicitly (`explicit(p)`: the scenario or the run sets p): one set, the
/// other a default, is likely a mistake; both set is a choice.
pub fn geometry_note(sample: &[InstanceSpec], explicit: &dyn Fn(Param) -> bool) -> Option<String> {
    if explicit(Param::CgToFrontAxle) && explicit(Param::CgToRearAxle) {
        return None;
    }
    sample
        .iter()
        .filter(|i| i.modes.model == ModelKind::FullCar)
        .find_map(|i| {
            let a = i.params[Param::CgToFrontAxle];
            let b = i.params[Param::CgToRearAxle];
            let (wheelbase, front) = (a + b, b / (a + b));
            let plausible = (WHEELBASE.0..=WHEELBASE.1).contains(&wheelbase)
                && (FRONT_SHARE.0..=FRONT_SHARE.1).contains(&front);
            (!plausible).then(|| {
                format!(
                    "full_car: cg_to_front_axle = {a} m and cg_to_rear_axle = {b} m give a {wheelbase:.2} m wheelbase \
                     with {:.0} % of the static load on the front axle (a saloon has {}–{} m and {:.0}–{:.0} %); kept as given",
                    front * 100.0,
                    WHEELBASE.0,
                    WHEELBASE.1,
                    FRONT_SHARE.0 * 100.0,
                    FRONT_SHARE.1 * 100.0
                )
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coeffs::{Control, Demand, Modes, Road, Supply};
    use crate::params::ParamValues;

    fn car(a: f64, b: f64, model: ModelKind) -> InstanceSpec {
        let mut params = ParamValues::default();
        params[Param::CgToFrontAxle] = a;
        params[Param::CgToRearAxle] = b;
        InstanceSpec {
            case: String::new(),
            modes: Modes {
                model,
                control: Control::Balance,
                road: Road::Sine,
                supply: Supply::Paper,
                demand: Demand::Pressure,
                tyre: crate::model::Tyre::Linear,
                friction: crate::model::FrictionLaw::Smooth,
                input_wheel: 3,
                friction_mask: 8,
                corner_laws: [None; 4],
            },
            params,
        }
    }

    #[test]
    fn the_geometry_note_appears_only_for_an_implausible_full_car_not_chosen_as_such() {
        let rear_only = |p: Param| p == Param::CgToRearAxle;
        let note = geometry_note(&[car(1.025, 3.204, ModelKind::FullCar)], &rear_only).unwrap();
        assert!(note.contains("4.23 m wheelbase"), "{note}");
        // Both distances set: a choice (Table 1's geometry on purpose), no note.
        let both = |_: Param| true;
        assert_eq!(
            geometry_note(&[car(1.025, 3.204, ModelKind::FullCar)], &both),
            None
        );
        // Plausible: a 2.7 m wheelbase with 56 % on the front axle.
        let none = |_: Param| false;
        assert_eq!(
            geometry_note(&[car(1.2, 1.5, ModelKind::FullCar)], &none),
            None
        );
        // The defaults are plausible.
        let d = ParamValues::default();
        assert_eq!(
            geometry_note(
                &[car(
                    d[Param::CgToFrontAxle],
                    d[Param::CgToRearAxle],
                    ModelKind::FullCar
                )],
                &none
            ),
            None
        );
        // A plausible wheelbase with nearly all the load on one axle.
        assert!(geometry_note(&[car(0.3, 2.5, ModelKind::FullCar)], &none).is_some());
        assert_eq!(
            geometry_note(&[car(1.025, 3.204, ModelKind::QuarterCar)], &none),
            None
        );
    }
}
