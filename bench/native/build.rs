//! Compiles the C reference as the issue that asked for it timed it: `-O3 -march=native -fno-math-errno`,
//! and `-fno-trapping-math` (which changes no number: it lets gcc compute both sides of a choice, so that
//! the batch's loop over its vehicles vectorises).
fn main() {
    println!("cargo:rerun-if-changed=src/model1.c");
    println!("cargo:rerun-if-changed=src/model1.h");
    cc::Build::new()
        .file("src/model1.c")
        .opt_level(3)
        .flag("-march=native")
        .flag("-fno-math-errno")
        .flag("-fno-trapping-math")
        .warnings(true)
        .compile("hm_model1");
}
