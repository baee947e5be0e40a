use muav_validate::agreement::{profiles::standard_profiles, *};
use muav_validate::model::Model;
use muav_validate::vehicle::load_urdf;
fn main() {
    let v = load_urdf(std::path::Path::new("urdf/muav.urdf")).unwrap();
    let m = Model::new(&v, 9.81);
    let cfg = LadderConfig::default();
    let profiles = standard_profiles(&v, &m).unwrap();
    let t0 = std::time::Instant::now();
    let ladder = engine_ladder(&v, &profiles, &cfg).unwrap();
    println!("engine ladder {:?}", t0.elapsed());
    let t0 = std::time::Instant::now();
    let r = judge_model(&m, &profiles, &ladder, &cfg).unwrap();
    println!("model {:?}", t0.elapsed());
    for p in &r.profiles {
        println!("== {} {:?}", p.profile, p.verdict);
        for c in &p.channels {
            println!(
                "{:>7} {:?} order {:?} D0 {:.3e} {:?}",
                c.channel,
                c.discrepancy
                    .iter()
                    .map(|d| format!("{d:.3e}"))
                    .collect::<Vec<_>>(),
                c.order.map(|o| (o * 100.0).round() / 100.0),
                c.extrapolated,
                c.verdict
            );
        }
    }
    println!("{:?}", r.mismatched_channels);
}
