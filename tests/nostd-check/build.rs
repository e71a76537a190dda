// A no_std binary gets `-nodefaultlibs`; link the C runtime (crt start-up, memcpy) by hand.
fn main() {
    println!("cargo:rustc-link-arg-bins=-lc");
}
