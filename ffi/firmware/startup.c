/* Reset: the FPU on, .bss zeroed, main; then stop the emulator through
 * semihosting. The vector table holds the stack top and the reset handler. */
#include <stdint.h>

extern uint32_t __bss_start, __bss_end, __stack_top;
int main(void);

static void semihosting_exit(int code) {
    /* SYS_EXIT_EXTENDED (0x20) with ADP_Stopped_ApplicationExit. */
    uint32_t block[2] = {0x20026u, (uint32_t)code};
    register uint32_t r0 __asm__("r0") = 0x20;
    register uint32_t *r1 __asm__("r1") = block;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    for (;;) {
    }
}

void reset_handler(void) {
    /* CPACR: full access to CP10 and CP11, the FPU. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n isb");
    for (uint32_t *p = &__bss_start; p < &__bss_end; p++) {
        *p = 0;
    }
    semihosting_exit(main());
}

static void hang(void) {
    semihosting_exit(70);
}

__attribute__((section(".isr_vector"), used)) void (*const vectors[16])(void) = {
    (void (*)(void))&__stack_top, reset_handler, hang, hang, hang, hang, hang, 0, 0, 0, 0,
    hang, hang, 0, hang, hang,
};
