//! `image_dds`'s encoder (`intel_tex_2`) ships prebuilt ISPC/C++ objects that reference the C++
//! runtime (`__gxx_personality_v0`). Since Rust 1.90, x86_64 Linux links with `rust-lld` by
//! default and the link fails with that symbol undefined, so ask for libstdc++ explicitly.
fn main() {
    println!("cargo:rustc-link-lib=stdc++");
}
