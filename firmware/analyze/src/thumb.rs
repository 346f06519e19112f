//! Stack use of one Thumb-2 function, from its machine code.
//!
//! Every instruction of the function's code (the ranges between `$t` and `$d` mapping symbols) is
//! decoded far enough to see whether it writes SP. The frame is the sum of every SP decrement
//! (`push`, `push.w`, `str rX, [sp, #-n]!`, `strd ... [sp, #-n]!`, `vpush`, `sub sp, #n`,
//! `sub.w`/`subw sp, sp, #n`, `sub sp, sp, rX` and `add sp, rX` with `rX` set by `movw`/`movt`/`movs`
//! just before). That sum is the exact frame when the function has one prologue, wherever
//! shrink-wrapping put it, and an upper bound otherwise. SP increments (`pop`, `add sp`, `vpop`)
//! and restores from the frame pointer r7 are not subtracted. Any other write to SP, and any
//! indirect branch or call, makes the result unknown instead of wrong.

/// What the code of one function does to the stack.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StackUse {
    /// Sum of every SP decrement, in bytes.
    pub frame: u32,
    /// Why the frame is not known (an SP write that is not understood), if it is not.
    pub unknown: Option<String>,
    /// Offsets of indirect calls and branches (`blx rX`, `bx rX`, `mov pc, rX`, `ldr pc, ...`).
    pub indirect: Vec<u32>,
}

fn thumb_expand_imm(imm12: u32) -> u32 {
    let imm8 = imm12 & 0xFF;
    if imm12 >> 10 == 0 {
        match (imm12 >> 8) & 3 {
            0 => imm8,
            1 => (imm8 << 16) | imm8,
            2 => (imm8 << 24) | (imm8 << 8),
            _ => imm8 * 0x0101_0101,
        }
    } else {
        (0x80 | (imm12 & 0x7F)).rotate_right(imm12 >> 7)
    }
}

/// Whether a halfword starts a 32-bit instruction.
pub fn is_wide(hw1: u16) -> bool {
    matches!(hw1 >> 11, 0b11101..=0b11111)
}

/// Decodes `code` (the bytes of one function, starting at offset 0) within the given code
/// ranges (offsets into `code`, from the mapping symbols).
pub fn stack_use(code: &[u8], ranges: &[(usize, usize)]) -> StackUse {
    let mut out = StackUse::default();
    let half = |at: usize| -> Option<u16> {
        let b = code.get(at..at + 2)?;
        Some(u16::from_le_bytes([b[0], b[1]]))
    };
    let mut unknown = |out: &mut StackUse, at: usize, what: &str| {
        if out.unknown.is_none() {
            out.unknown = Some(format!("{what} at +{at:#x}"));
        }
    };
    for &(start, end) in ranges {
        let mut at = start;
        // Register values known from `movw`/`movt`/`movs` immediately before.
        let mut consts: [Option<u32>; 16] = [None; 16];
        while at + 2 <= end {
            let Some(hw1) = half(at) else { break };
            if is_wide(hw1) {
                let Some(hw2) = half(at + 2) else {
                    unknown(&mut out, at, "truncated 32-bit instruction");
                    break;
                };
                let keep = wide(hw1, hw2, at, &mut consts, &mut out, &mut unknown);
                if !keep {
                    consts = [None; 16];
                }
                at += 4;
            } else {
                let keep = narrow(hw1, at, &mut consts, &mut out, &mut unknown);
                if !keep {
                    consts = [None; 16];
                }
                at += 2;
            }
        }
    }
    out
}

type Unknown<'a> = dyn FnMut(&mut StackUse, usize, &str) + 'a;

/// One 16-bit instruction; returns whether the known register constants survive it.
fn narrow(
    hw: u16,
    at: usize,
    consts: &mut [Option<u32>; 16],
    out: &mut StackUse,
    unknown: &mut Unknown<'_>,
) -> bool {
    let hw32 = u32::from(hw);
    if hw & 0xFE00 == 0xB400 {
        // push {reglist[, lr]}
        out.frame += 4 * ((hw32 & 0xFF).count_ones() + ((hw32 >> 8) & 1));
    } else if hw & 0xFF80 == 0xB080 {
        // sub sp, #imm7*4
        out.frame += (hw32 & 0x7F) * 4;
    } else if hw & 0xFF00 == 0x4400 {
        // add Rdn, Rm (high registers)
        let rdn = ((hw32 >> 4) & 0x8) | (hw32 & 7);
        let rm = ((hw32 >> 3) & 0xF) as usize;
        if rdn == 13 {
            match consts[rm] {
                Some(v) if (v as i32) < 0 => out.frame += (v as i32).unsigned_abs(),
                Some(_) => {}
                None => unknown(out, at, "add sp, rM with an unknown rM"),
            }
        } else if rdn == 15 {
            out.indirect.push(at as u32);
        }
    } else if hw & 0xFF00 == 0x4600 {
        // mov Rd, Rm (high registers)
        let rd = ((hw32 >> 4) & 0x8) | (hw32 & 7);
        let rm = (hw32 >> 3) & 0xF;
        if rd == 13 && rm != 7 {
            unknown(out, at, "mov sp, rM (not the frame pointer r7)");
        } else if rd == 15 {
            out.indirect.push(at as u32);
        }
    } else if hw & 0xFF07 == 0x4700 {
        // bx Rm / blx Rm
        let rm = (hw32 >> 3) & 0xF;
        if rm != 14 || hw & 0x80 != 0 {
            out.indirect.push(at as u32);
        }
    } else if hw & 0xF800 == 0x2000 {
        // movs Rd, #imm8
        consts[((hw32 >> 8) & 7) as usize] = Some(hw32 & 0xFF);
        return true;
    }
    false
}

/// One 32-bit instruction; returns whether the known register constants survive it.
fn wide(
    hw1: u16,
    hw2: u16,
    at: usize,
    consts: &mut [Option<u32>; 16],
    out: &mut StackUse,
    unknown: &mut Unknown<'_>,
) -> bool {
    let (h1, h2) = (u32::from(hw1), u32::from(hw2));
    let rn = h1 & 0xF;
    let rd = (h2 >> 8) & 0xF;
    if h1 & 0xFE40 == 0xE800 {
        // ldm/stm: 1110 100 op(2) 0 W L Rn
        let (op, w, l) = ((h1 >> 7) & 3, (h1 >> 5) & 1, (h1 >> 4) & 1);
        if rn == 13 && w == 1 {
            match (op, l) {
                (2, 0) => out.frame += 4 * h2.count_ones(), // stmdb sp!, {...} (push.w)
                (1, 1) => {}                                // ldmia sp!, {...} (pop.w)
                _ => unknown(out, at, "ldm/stm with SP writeback"),
            }
        }
        if l == 1 && h2 & 0x8000 != 0 && !(rn == 13 && op == 1) {
            out.indirect.push(at as u32); // ldm loading pc from a non-stack base
        }
    } else if h1 & 0xFE40 == 0xE840 {
        // ldrd/strd (and exclusives, tbb/tbh): 1110 100 P U 1 W L Rn
        let (u, w) = ((h1 >> 7) & 1, (h1 >> 5) & 1);
        if rn == 13 && w == 1 && u == 0 {
            out.frame += (h2 & 0xFF) * 4;
        }
    } else if h1 & 0xFE00 == 0xEC00 && h2 & 0x0E00 == 0x0A00 {
        // vstm/vldm/vpush/vpop: 1110 110 P U D W L Rn | Vd 101x imm8
        let (p, u, w, l) = ((h1 >> 8) & 1, (h1 >> 7) & 1, (h1 >> 5) & 1, (h1 >> 4) & 1);
        if rn == 13 && w == 1 {
            match (p, u, l) {
                (1, 0, 0) => out.frame += (h2 & 0xFF) * 4, // vpush
                (0, 1, 1) => {}                            // vpop
                _ => unknown(out, at, "vldm/vstm with SP writeback"),
            }
        }
    } else if h1 & 0xFE80 == 0xF800 {
        // single loads/stores (T2/T4 forms): 1111 100 S 0 size L Rn
        let l = (h1 >> 4) & 1;
        let rt = h2 >> 12;
        if rn == 13 && h2 & 0x800 != 0 && (h2 >> 8) & 1 == 1 {
            // [sp, #+-imm8]! or [sp], #+-imm8
            if (h2 >> 9) & 1 == 0 {
                out.frame += h2 & 0xFF;
            }
        }
        if l == 1 && rt == 13 {
            unknown(out, at, "load into SP");
        } else if l == 1 && rt == 15 {
            let post_pop = rn == 13 && h2 & 0x0F00 == 0x0B00; // ldr pc, [sp], #imm (return)
            if !post_pop {
                out.indirect.push(at as u32);
            }
        }
    } else if h1 & 0xFE80 == 0xF880 {
        // single loads/stores, imm12 form: no writeback; loads into SP or PC
        let l = (h1 >> 4) & 1;
        let rt = h2 >> 12;
        if l == 1 && rt == 13 {
            unknown(out, at, "load into SP");
        } else if l == 1 && rt == 15 {
            out.indirect.push(at as u32);
        }
    } else if h1 & 0xFA00 == 0xF000 && h2 & 0x8000 == 0 {
        // data processing, modified immediate: 11110 i 0 op(4) S Rn | 0 imm3 Rd imm8
        let op = (h1 >> 5) & 0xF;
        if rd == 13 {
            let imm =
                thumb_expand_imm(((h1 >> 10) & 1) << 11 | ((h2 >> 12) & 7) << 8 | (h2 & 0xFF));
            match (op, rn) {
                (0b1101, 13) => out.frame += imm, // sub.w sp, sp, #imm
                (0b1000, 13) => {}                // add.w sp, sp, #imm
                (0b1101 | 0b1000, 7) => {}        // restore from the frame pointer
                _ => unknown(out, at, "data-processing immediate writing SP"),
            }
        }
    } else if h1 & 0xFA00 == 0xF200 && h2 & 0x8000 == 0 {
        // data processing, plain binary immediate: 11110 i 1 op(5) Rn | 0 imm3 Rd imm8
        let op = (h1 >> 4) & 0x1F;
        let imm12 = ((h1 >> 10) & 1) << 11 | ((h2 >> 12) & 7) << 8 | (h2 & 0xFF);
        let imm16 = (h1 & 0xF) << 12 | imm12;
        match op {
            0b00100 if rd != 13 => {
                consts[rd as usize] = Some(imm16); // movw
                return true;
            }
            0b01100 if rd != 13 => {
                consts[rd as usize] = consts[rd as usize].map(|lo| (lo & 0xFFFF) | imm16 << 16);
                return true;
            }
            _ if rd == 13 => match (op, rn) {
                (0b01010, 13) => out.frame += imm12, // subw sp, sp, #imm12
                (0b00000, 13) => {}                  // addw sp, sp, #imm12
                (0b01010 | 0b00000, 7) => {}
                _ => unknown(out, at, "data-processing immediate writing SP"),
            },
            _ => {}
        }
    } else if h1 & 0xFE00 == 0xEA00 {
        // data processing, shifted register: 1110 101 op(4) S Rn | 0 imm3 Rd imm2 type Rm
        let op = (h1 >> 5) & 0xF;
        let rm = (h2 & 0xF) as usize;
        let unshifted = h2 & 0x70F0 == 0;
        if rd == 13 {
            match (op, rn, consts[rm]) {
                (0b1101, 13, Some(v)) if unshifted => out.frame += v, // sub.w sp, sp, rM
                (0b1000, 13, Some(v)) if unshifted => {
                    if (v as i32) < 0 {
                        out.frame += (v as i32).unsigned_abs();
                    }
                }
                (0b0010, 0xF, _) if rm == 7 && unshifted => {} // mov.w sp, r7
                _ => unknown(out, at, "register data-processing writing SP"),
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(ws: &[u16]) -> Vec<u8> {
        ws.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    fn frame(ws: &[u16]) -> StackUse {
        let code = words(ws);
        stack_use(&code, &[(0, code.len())])
    }

    #[test]
    fn prologues_add_up() {
        // push {r4, r5, r6, r7, lr}; add r7, sp, #12; push.w {r8, r9, r10, r11};
        // vpush {d8-d15}; sub sp, #16; ... ; add sp, #16; vpop; pop.w; pop {r4-r7, pc}
        let f = frame(&[
            0xB5F0, 0xAF03, 0xE92D, 0x0F00, 0xED2D, 0x8B10, 0xB084, 0xB004, 0xECBD, 0x8B10, 0xE8BD,
            0x0F00, 0xBDF0,
        ]);
        assert_eq!(f.frame, 20 + 16 + 64 + 16);
        assert_eq!(f.unknown, None);
        assert!(f.indirect.is_empty());
    }

    #[test]
    fn large_frames_by_immediate_and_register() {
        // sub.w sp, sp, #0x1000 (i=0, imm3=2, imm8=0x80 -> 0x80 ror 5? use subw instead)
        // subw sp, sp, #4095: F6AD 7DFF
        assert_eq!(frame(&[0xF6AD, 0x7DFF]).frame, 4095);
        // sub.w sp, sp, #0x400 : modified immediate 0x400 = 0x80 ror 25 -> imm12 = 0b1100_1000_0000
        // i=1, imm3=0b100, imm8=0x00: hw1 = F5AD, hw2 = 0x4D00 | imm8
        assert_eq!(frame(&[0xF5AD, 0x6D80]).frame, thumb_expand_imm(0xE80));
        // movw r12, #0x5678; movt r12, #0; sub.w sp, sp, r12
        let f = frame(&[0xF245, 0x6C78, 0xF2C0, 0x0C00, 0xEBAD, 0x0D0C]);
        assert_eq!(f.frame, 0x5678);
        // str lr, [sp, #-4]!
        assert_eq!(frame(&[0xF84D, 0xED04]).frame, 4);
    }

    #[test]
    fn unknown_sp_writes_and_indirect_calls_are_flagged() {
        // sub.w sp, sp, r12 without a known r12
        assert!(frame(&[0xEBAD, 0x0D0C]).unknown.is_some());
        // mov sp, r4
        assert!(frame(&[0x46A5]).unknown.is_some());
        // mov sp, r7 is a restore
        assert!(frame(&[0x46BD]).unknown.is_none());
        // blx r3; bx lr (a return, not indirect)
        let f = frame(&[0x4798, 0x4770]);
        assert_eq!(f.indirect, vec![0]);
    }

    #[test]
    fn data_ranges_are_skipped() {
        // push {r4, lr}; then a literal that looks like `sub sp, #508`.
        let code = words(&[0xB510, 0xB0FF]);
        assert_eq!(stack_use(&code, &[(0, 2)]).frame, 8);
    }

    #[test]
    fn modified_immediates_expand() {
        assert_eq!(thumb_expand_imm(0x0AB), 0xAB);
        assert_eq!(thumb_expand_imm(0x1AB), 0x00AB_00AB);
        assert_eq!(thumb_expand_imm(0x3AB), 0xABAB_ABAB);
        // 0x4FF: rotate 0xFF by 9 -> 0x7F80_0000
        assert_eq!(thumb_expand_imm(0x4FF), 0xFF_u32.rotate_right(9));
    }
}
