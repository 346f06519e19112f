//! `libquadcable.a`: the C ABI of the modules in `QUADCABLE_CAPI_DIR` as a `no_std` static
//! library. Link it with the headers `quadcable_<module>.h` written next to the wrappers.
#![no_std]

// The `#[no_mangle]` wrappers of this rlib are what the archive exports.
extern crate quadcable_capi;

/// Never reached: `quadcable-no-panic-proof` shows at link time that no wrapper can panic. A
/// `no_std` static library still needs a handler; spinning keeps it free of any symbol the C side
/// would have to provide.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
