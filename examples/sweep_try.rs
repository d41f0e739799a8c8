use biandan::analysis::sweep::*;
use biandan::analysis::Silent;
use biandan::model::*;
fn main() {
    let p = Params {
        suspension_damping: 100.0,
        ..Preset::Ch4Energetics.params()
    };
    let ks: Vec<f64> = (0..301).map(|i| i as f64 * 50.0).collect();
    let t = std::time::Instant::now();
    let pts = run_sweep(
        &p,
        &Touchdown::chapter4(),
        (&Axis::parse("suspension_stiffness").unwrap(), &ks),
        None,
        Mode::Simulate {
            transient: 60,
            measure: 10,
        },
        SimOptions::with_rtol(1e-9),
        &Silent,
    )
    .unwrap();
    println!("{:?}", t.elapsed());
    for pt in pts.iter().step_by(10) {
        match &pt.summary {
            Some(s) => println!(
                "K={:.0} v={:.3} f={:.3} peak={:.0} bodyA={:.4} loadA={:.4}",
                pt.values[0],
                s.avg_speed,
                s.stride_frequency_hz,
                s.peak_load_force,
                s.body_amplitude,
                s.load_amplitude
            ),
            None => println!("K={:.0} {:?}", pt.values[0], pt.outcome),
        }
    }
    let r = Preset::Ch4Rigid.params();
    let mut sim = Simulation::new(&r, &Touchdown::chapter4(), SimOptions::default()).unwrap();
    let mut rec = vec![];
    stride::run(&mut sim, 70, &mut NoObserver, |x| {
        rec.push(*x);
        true
    });
    let s = summarize(&rec[60..], false).unwrap();
    println!(
        "rigid v={:.3} f={:.3} peak={:.0}",
        s.avg_speed, s.stride_frequency_hz, s.peak_load_force
    );
}
