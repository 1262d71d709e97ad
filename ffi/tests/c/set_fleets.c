/* A set policy (the set body: one parameter set for any fleet) flown through the C ABI
 * on fleets of several sizes of the paper mission: for each, UAV 1 in static storage,
 * its targets on a fixed grid, one action, printed as its bits (the Rust test requires
 * the host's). The policy file is named by argv[1]. Exits 0 when every status holds. */
#include <math.h>
#include <stdio.h>

#include "check.h"
#include "glide.h"

static _Alignas(16) uint8_t storage[1 << 16];
static uint8_t policy[1 << 20];

/* UAVs, mines, targets of each fleet flown. */
static const uint32_t FLEETS[][3] = {{2, 2, 2}, {4, 4, 4}, {7, 5, 6}, {16, 16, 16}};

int main(int argc, char **argv) {
    CHECK(argc == 2);
    size_t policy_len = read_policy(argv[1], policy, sizeof policy);
    CHECK(policy_len > 0);
    CHECK(glide_uav_storage_size() <= sizeof storage);

    for (size_t k = 0; k < sizeof FLEETS / sizeof FLEETS[0]; k++) {
        const uint32_t *n = FLEETS[k];
        const GlideScenario mission = {.preset = 2, .fidelity = 0, .uavs = n[0], .mines = n[1],
                                       .targets = n[2], .broadcast_period_steps = 0};
        float targets[2 * 16];
        for (uint32_t t = 0; t < n[2]; t++) {
            targets[2 * t] = -400.0f + 50.0f * (float)t;
            targets[2 * t + 1] = 300.0f - 37.5f * (float)t;
        }
        CHECK(glide_uav_init(storage, sizeof storage, policy, policy_len, &mission, targets,
                             n[2], 1) == GLIDE_STATUS_OK);
        float action[3] = {9.0f, 9.0f, 9.0f};
        CHECK(glide_uav_act(storage, action) == GLIDE_STATUS_OK);
        union {
            float f;
            uint32_t u;
        } bits[3];
        for (int j = 0; j < 3; j++) {
            CHECK(isfinite(action[j]) && action[j] >= -1.0f && action[j] <= 1.0f);
            bits[j].f = action[j];
        }
        printf("fleet %u/%u/%u action %08x %08x %08x\n", n[0], n[1], n[2], bits[0].u, bits[1].u,
               bits[2].u);
    }
    return 0;
}
