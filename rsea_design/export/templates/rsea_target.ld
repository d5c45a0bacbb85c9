/* rsea_target.ld: memory of the emulated board (lm3s6965evb: 256 KB flash at 0, 64 KB SRAM at
 * 0x20000000) for the harness of `export --verify --target`. The emulator loads .data straight
 * into RAM (no copy at start-up); rdimon's crt0 clears .bss and sets the heap after `end`. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 64K
}
ENTRY(_start)
SECTIONS
{
    .vectors : { KEEP(*(.rsea_vectors)) } > FLASH
    .text : { *(.text*) KEEP(*(.init)) KEEP(*(.fini)) } > FLASH
    .rodata : { *(.rodata*) } > FLASH
    .ARM.extab : { *(.ARM.extab*) } > FLASH
    .ARM.exidx : { __exidx_start = .; *(.ARM.exidx*) __exidx_end = .; } > FLASH
    .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array))
                       PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
    .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*)))
                    KEEP(*(.init_array)) PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
    .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(.fini_array))
                    PROVIDE_HIDDEN(__fini_array_end = .); } > FLASH
    .data : { *(.data*) } > RAM
    .bss : { __bss_start__ = .; *(.bss*) *(COMMON) __bss_end__ = .; } > RAM
    end = .;
    _end = .;
    __end__ = .;
}
