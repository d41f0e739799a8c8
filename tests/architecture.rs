//! Invariant: the core (`model`, `integrate`, `analysis`, `pole`) knows nothing of
//! HTTP, async, storage or JSON, and never reaches up into `jobs` or `api`.

use std::path::Path;

const CORE: [&str; 4] = ["model", "integrate", "analysis", "pole"];
const FORBIDDEN: [&str; 12] = [
    "axum",
    "tokio",
    "hyper",
    "tower",
    "serde",
    "sqlx",
    "utoipa",
    "rayon::ThreadPool",
    "crate::api",
    "crate::jobs",
    "reqwest",
    "async fn",
];

fn scan(dir: &Path, hits: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            scan(&p, hits);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let text = std::fs::read_to_string(&p).unwrap();
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for f in FORBIDDEN {
                    if code.contains(f) {
                        hits.push(format!("{}:{}: {}", p.display(), n + 1, line.trim()));
                    }
                }
            }
        }
    }
}

#[test]
fn the_core_never_imports_http_async_storage_or_json() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut hits = vec![];
    for m in CORE {
        scan(&src.join(m), &mut hits);
    }
    assert!(
        hits.is_empty(),
        "the core must stay pure:\n{}",
        hits.join("\n")
    );
}

#[test]
fn main_stays_thin() {
    let main =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/main.rs")).unwrap();
    assert!(
        main.lines().count() < 250,
        "main.rs is configuration, telemetry and start only"
    );
    assert!(!main.contains("Simulation::"), "no model code in main");
}
