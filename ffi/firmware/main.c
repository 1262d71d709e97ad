/* One UAV of a D-GLIDE episode in the loop: the host runs the world, the
 * base and the other UAVs, and exchanges the real wire bytes with this
 * firmware over the emulated UART (frames: a little-endian u32 length, then
 * the bytes). Per step the firmware sends its action; the host answers with
 * this UAV's report of the step and the base's broadcast, if one was sent.
 *
 *   host -> fw: policy, scenario (GlideScenario's fields), targets, uav index
 *   fw -> host: the status of the self-test and of glide_uav_init, glide_uav_storage_size()
 *   loop:  fw -> host: status, action (3 f32)
 *          host -> fw: report (length 0xFFFFFFFF: the episode is over), broadcast (length 0: none)
 *   at the end, fw -> host: the peak stack of the start (init) and of the flight, bytes
 */
#include <stdint.h>
#include <string.h>

#include "glide.h"

/* CMSDK APB UART0 of the MPS2 AN386. */
#define UART_DATA (*(volatile uint32_t *)0x40004000u)
#define UART_STATE (*(volatile uint32_t *)0x40004004u)
#define UART_CTRL (*(volatile uint32_t *)0x40004008u)
#define UART_BAUDDIV (*(volatile uint32_t *)0x40004010u)

static void uart_init(void) {
    UART_BAUDDIV = 16;
    UART_CTRL = 3; /* TX and RX enabled */
}

static uint8_t get_byte(void) {
    while (!(UART_STATE & 2u)) {
    }
    return (uint8_t)UART_DATA;
}

static void put_byte(uint8_t b) {
    while (UART_STATE & 1u) {
    }
    UART_DATA = b;
}

static uint32_t get_u32(void) {
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) {
        v |= (uint32_t)get_byte() << (8 * k);
    }
    return v;
}

static void put_u32(uint32_t v) {
    for (int k = 0; k < 4; k++) {
        put_byte((uint8_t)(v >> (8 * k)));
    }
}

/* Reads a frame into buf (at most cap bytes); returns its length, or
 * 0xFFFFFFFF (the end) or 0xFFFFFFFE (too long). */
static uint32_t get_frame(uint8_t *buf, uint32_t cap) {
    uint32_t n = get_u32();
    if (n == 0xFFFFFFFFu) {
        return n;
    }
    for (uint32_t k = 0; k < n; k++) {
        uint8_t b = get_byte();
        if (k < cap) {
            buf[k] = b;
        }
    }
    return n <= cap ? n : 0xFFFFFFFEu;
}

extern uint32_t __bss_end, __stack_top;

/* Fills the free stack with a pattern (below the current frame). */
static void paint_stack(void) {
    uint32_t *here = (uint32_t *)__builtin_frame_address(0) - 64;
    for (uint32_t *p = &__bss_end; p < here; p++) {
        *p = 0xA5A5A5A5u;
    }
}

/* The deepest the stack has been since paint_stack, bytes. */
static uint32_t peak_stack(void) {
    uint32_t *p = &__bss_end;
    while (p < &__stack_top && *p == 0xA5A5A5A5u) {
        p++;
    }
    return (uint32_t)((uintptr_t)&__stack_top - (uintptr_t)p);
}

static _Alignas(16) uint8_t uav[1 << 14];
static _Alignas(4) uint8_t policy[1 << 20]; /* aligned: the weights are then read as floats */
static uint8_t message[2048];

int main(void) {
    paint_stack();
    uart_init();
    uint32_t policy_len = get_frame(policy, sizeof policy);
    GlideScenario scenario = {0}; /* every field set below; settings NULL */
    scenario.preset = (uint8_t)get_u32();
    scenario.fidelity = (uint8_t)get_u32();
    scenario.uavs = get_u32();
    scenario.mines = get_u32();
    scenario.targets = get_u32();
    scenario.broadcast_period_steps = get_u32();
    float targets[64];
    uint32_t num_targets = get_u32();
    for (uint32_t k = 0; k < 2 * num_targets && k < 64; k++) {
        uint32_t bits = get_u32();
        memcpy(&targets[k], &bits, 4);
    }
    uint32_t index = get_u32();
    put_u32((uint32_t)glide_self_test());
    GlideStatus init = policy_len <= sizeof policy && glide_uav_storage_size() <= sizeof uav
                           ? glide_uav_init(uav, sizeof uav, policy, policy_len, &scenario,
                                            targets, num_targets, index)
                           : GLIDE_STATUS_BAD_STORAGE;
    put_u32((uint32_t)init);
    put_u32((uint32_t)glide_uav_storage_size());
    if (init != GLIDE_STATUS_OK) {
        return 1;
    }
    uint32_t init_stack = peak_stack();
    paint_stack();
    for (;;) {
        float action[3];
        GlideStatus s = glide_uav_act(uav, action);
        put_u32((uint32_t)s);
        for (int k = 0; k < 3; k++) {
            uint32_t bits;
            memcpy(&bits, &action[k], 4);
            put_u32(bits);
        }
        uint32_t n = get_frame(message, sizeof message);
        if (n == 0xFFFFFFFFu) {
            put_u32(init_stack);
            put_u32(peak_stack());
            return 0;
        }
        GlideStatus sensed = n <= sizeof message ? glide_uav_sense(uav, message, n)
                                                 : GLIDE_STATUS_BAD_MESSAGE;
        n = get_frame(message, sizeof message);
        GlideStatus received = GLIDE_STATUS_OK;
        if (n > 0) {
            received = n <= sizeof message ? glide_uav_receive(uav, message, n)
                                           : GLIDE_STATUS_BAD_MESSAGE;
        }
        if (sensed != GLIDE_STATUS_OK || received != GLIDE_STATUS_OK) {
            put_u32(0xBADu);
            return 2;
        }
    }
}
