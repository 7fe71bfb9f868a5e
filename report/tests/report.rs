//! The committed reproduction report is what the code produces; outside the repository the report refuses
//! at once.

fn report(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_hawkmoth-report"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("hawkmoth-report runs")
}

#[test]
fn outside_the_repository_it_refuses_before_any_work() {
    let dir = std::env::temp_dir().join(format!("hawkmoth-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for args in [&[][..], &["--check"][..]] {
        let out = report(args, &dir);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("docs/reproduction.md"), "{args:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn committed_reproduction_report_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/reproduction.md");
    let out = report(&["--check", "--output", path], std::path::Path::new(env!("CARGO_MANIFEST_DIR")));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
