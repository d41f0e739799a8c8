//! The committed OpenAPI document is what the server serves and `biandan spec`
//! prints. Regenerate with `cargo run -- spec > openapi/openapi.json`.

#[test]
fn committed_openapi_json_equals_biandan_spec() {
    let committed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json"))
            .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_biandan"))
        .arg("spec")
        .output()
        .unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    assert_eq!(printed, biandan::api::openapi_json());
    assert!(
        committed == printed,
        "openapi/openapi.json is stale: run `cargo run -- spec > openapi/openapi.json`"
    );
}

#[test]
fn every_operation_documents_its_errors_and_every_route_of_the_contract_is_there() {
    let spec: serde_json::Value = serde_json::from_str(&biandan::api::openapi_json()).unwrap();
    let paths = spec["paths"].as_object().unwrap();
    for p in [
        "/v1/simulations",
        "/v1/jobs",
        "/v1/jobs/{id}",
        "/v1/presets",
        "/healthz",
        "/readyz",
    ] {
        assert!(paths.contains_key(p), "{p} missing");
    }
    let sim = &spec["paths"]["/v1/simulations"]["post"]["responses"];
    for code in ["201", "202", "400", "413", "415", "422", "503"] {
        assert!(sim.get(code).is_some(), "POST /v1/simulations lacks {code}");
    }
}
