/* The C ABI from C: a UAV in static storage, its policy read from the file
 * named by argv[1], one action; every status checked. Exits 0 when all hold. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "glide.h"

static _Alignas(16) uint8_t storage[1 << 16];
static uint8_t policy[1 << 20];

int main(int argc, char **argv) {
    CHECK(argc == 2);
    size_t policy_len = read_policy(argv[1], policy, sizeof policy);
    CHECK(policy_len > 0);

    CHECK(glide_version() > 0);
    CHECK(glide_self_test() == GLIDE_STATUS_OK);
    CHECK(glide_uav_storage_size() <= sizeof storage);
    CHECK(glide_uav_storage_align() <= 16);

    const GlideScenario paper = {.preset = 0, .fidelity = 0, .uavs = 4, .mines = 4, .targets = 4,
                                 .broadcast_period_steps = 0};
    const float targets[8] = {100.0f, 200.0f, -150.0f, 50.0f, 0.0f, -300.0f, 250.0f, 250.0f};
    float action[3] = {9.0f, 9.0f, 9.0f};

    CHECK(glide_uav_act(storage, action) == GLIDE_STATUS_NOT_INITIALIZED);
    CHECK(glide_uav_init(NULL, sizeof storage, policy, policy_len, &paper, targets, 4, 0) ==
          GLIDE_STATUS_NULL_POINTER);
    CHECK(glide_uav_init(storage, 8, policy, policy_len, &paper, targets, 4, 0) ==
          GLIDE_STATUS_BAD_STORAGE);
    CHECK(glide_uav_init(storage, sizeof storage, policy, policy_len - 1, &paper, targets, 4, 0) ==
          GLIDE_STATUS_BAD_POLICY);
    CHECK(glide_uav_init(storage, sizeof storage, policy, policy_len, &paper, targets, 3, 0) ==
          GLIDE_STATUS_BAD_SCENARIO);
    /* Target positions the kernel refuses in a layout: NaN, infinite, far off the arena. */
    const float off[3] = {NAN, INFINITY, 1e30f};
    for (int k = 0; k < 3; k++) {
        float bad[8];
        memcpy(bad, targets, sizeof bad);
        bad[2] = off[k];
        CHECK(glide_uav_init(storage, sizeof storage, policy, policy_len, &paper, bad, 4, 1) ==
              GLIDE_STATUS_BAD_SCENARIO);
    }
    CHECK(glide_uav_init(storage, sizeof storage, policy, policy_len, &paper, targets, 4, 1) ==
          GLIDE_STATUS_OK);

    const uint8_t junk[4] = {'j', 'u', 'n', 'k'};
    CHECK(glide_uav_receive(storage, junk, sizeof junk) == GLIDE_STATUS_BAD_MESSAGE);
    CHECK(glide_uav_act(storage, NULL) == GLIDE_STATUS_NULL_POINTER);
    CHECK(glide_uav_act(storage, action) == GLIDE_STATUS_OK);
    for (int k = 0; k < 3; k++) {
        CHECK(isfinite(action[k]) && action[k] >= -1.0f && action[k] <= 1.0f);
    }
    printf("smoke.c: action %a %a %a\n", action[0], action[1], action[2]);
    return 0;
}
