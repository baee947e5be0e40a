use muav_validate::agreement::{defects::PlantedDefect, profiles::standard_profiles, *};
use muav_validate::model::Model;
use muav_validate::vehicle::load_urdf;
fn main() {
    let v = load_urdf(std::path::Path::new("urdf/muav.urdf")).unwrap();
    let m = Model::new(&v, 9.81);
    let cfg = LadderConfig::default();
    let profiles = standard_profiles(&v, &m).unwrap();
    let ladder = engine_ladder(&v, &profiles, &cfg).unwrap();
    for d in PlantedDefect::ALL {
        let dm = d.model(&v, 9.81);
        match judge_model(&dm, &profiles, &ladder, &cfg) {
            Ok(r) => {
                let mut best = (0.0, String::new());
                for p in &r.profiles {
                    for c in &p.channels {
                        let ratio = c.extrapolated.abs() / c.tolerance;
                        if ratio > best.0 {
                            best = (
                                ratio,
                                format!(
                                    "{}/{} D0={:.3e} order={:?}",
                                    p.profile, c.channel, c.extrapolated, c.order
                                ),
                            );
                        }
                    }
                }
                println!(
                    "{:?}: {:?} n_mismatch={} max ratio {:.1} at {}",
                    d,
                    r.verdict,
                    r.mismatched_channels.len(),
                    best.0,
                    best.1
                );
            }
            Err(e) => println!("{:?}: error {e}", d),
        }
    }
}
