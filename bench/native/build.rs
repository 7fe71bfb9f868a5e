//! Compiles the C reference as the issue that asked for it timed it: `-O3 -march=native -fno-math-errno`.
fn main() {
    println!("cargo:rerun-if-changed=src/model1.c");
    println!("cargo:rerun-if-changed=src/model1.h");
    cc::Build::new()
        .file("src/model1.c")
        .opt_level(3)
        .flag("-march=native")
        .flag("-fno-math-errno")
        .warnings(true)
        .compile("hm_model1");
}
