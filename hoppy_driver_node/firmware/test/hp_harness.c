/*
 * Host test harness for hoppy_proto.c, driven line by line on stdin by the Rust test
 * tests/golden.rs (not firmware code: it uses stdio).
 *   E kind seq fields...      -> "H <hex>"          encode one frame
 *   D <hex>                   -> "F kind seq fields..." per frame, "X <err>" per rejected
 *                                block, then "S frames cobs crc truncated oversized
 *                                malformed lost seq_resets"
 *   WI timeout_us             watchdog init
 *   WS ms                     -> "M <ms in force>"
 *   WC now_us seq flags hip_mv knee_mv
 *   WE engage
 *   WO now_us faults          -> "O hip_mv knee_mv status"
 * Field order per kind is the order of PROTOCOL.md's tables.
 */
#include "hoppy_proto.h"
#include <stdio.h>
#include <stdlib.h>

static long long vals[64];

static int split(char *s, long long *out, int max)
{
    int n = 0;
    char *end;
    while (n < max) {
        long long v = strtoll(s, &end, 10);
        if (end == s) {
            break;
        }
        out[n++] = v;
        s = end;
    }
    return n;
}

static void print_frame(const hp_frame_t *f)
{
    unsigned k;
    printf("F %u %u", (unsigned)f->kind, (unsigned)f->seq);
    switch (f->kind) {
    case HP_KIND_SENSOR: {
        const hp_sensor_t *s = &f->u.sensor;
        printf(" %lu %ld %ld %d %d %u %u %u %u %lu", (unsigned long)s->t_us, (long)s->hip_counts,
               (long)s->knee_counts, (int)s->hip_current_ma, (int)s->knee_current_ma,
               (unsigned)s->contact_adc, (unsigned)s->status, (unsigned)s->faults,
               (unsigned)s->cmd_seq, (unsigned long)s->cmd_host_time_us);
        break;
    }
    case HP_KIND_COMMAND:
        printf(" %lu %d %d %u", (unsigned long)f->u.command.host_time_us, (int)f->u.command.hip_mv,
               (int)f->u.command.knee_mv, (unsigned)f->u.command.flags);
        break;
    case HP_KIND_HELLO:
        printf(" %lu %u", (unsigned long)f->u.hello.host_time_us, (unsigned)f->u.hello.watchdog_ms);
        break;
    case HP_KIND_DEVICE_INFO:
        printf(" %lu", (unsigned long)f->u.device_info.t_us);
        for (k = 0; k < HP_FIRMWARE_ID_LEN; k++) {
            printf(" %u", (unsigned)f->u.device_info.firmware_id[k]);
        }
        printf(" %lu %lu %u %u", (unsigned long)f->u.device_info.hip_cpr_x10,
               (unsigned long)f->u.device_info.knee_cpr_x10,
               (unsigned)f->u.device_info.sensor_rate_hz, (unsigned)f->u.device_info.watchdog_ms);
        break;
    case HP_KIND_HEARTBEAT:
        printf(" %lu %u", (unsigned long)f->u.heartbeat.t_us, (unsigned)f->u.heartbeat.state);
        break;
    default:
        printf(" %u", (unsigned)f->u.estop.engage);
        break;
    }
    printf("\n");
}

static void build(hp_frame_t *f, const long long *v)
{
    unsigned k;
    memset(f, 0, sizeof(*f));
    f->kind = (uint16_t)v[0];
    f->seq = (uint16_t)v[1];
    v += 2;
    switch (f->kind) {
    case HP_KIND_SENSOR:
        f->u.sensor.t_us = (uint32_t)v[0];
        f->u.sensor.hip_counts = (int32_t)v[1];
        f->u.sensor.knee_counts = (int32_t)v[2];
        f->u.sensor.hip_current_ma = (int16_t)v[3];
        f->u.sensor.knee_current_ma = (int16_t)v[4];
        f->u.sensor.contact_adc = (uint16_t)v[5];
        f->u.sensor.status = (uint16_t)v[6];
        f->u.sensor.faults = (uint16_t)v[7];
        f->u.sensor.cmd_seq = (uint16_t)v[8];
        f->u.sensor.cmd_host_time_us = (uint32_t)v[9];
        break;
    case HP_KIND_COMMAND:
        f->u.command.host_time_us = (uint32_t)v[0];
        f->u.command.hip_mv = (int16_t)v[1];
        f->u.command.knee_mv = (int16_t)v[2];
        f->u.command.flags = (uint16_t)v[3];
        break;
    case HP_KIND_HELLO:
        f->u.hello.host_time_us = (uint32_t)v[0];
        f->u.hello.watchdog_ms = (uint16_t)v[1];
        break;
    case HP_KIND_DEVICE_INFO:
        f->u.device_info.t_us = (uint32_t)v[0];
        for (k = 0; k < HP_FIRMWARE_ID_LEN; k++) {
            f->u.device_info.firmware_id[k] = (hp_byte_t)v[1 + k];
        }
        f->u.device_info.hip_cpr_x10 = (uint32_t)v[13];
        f->u.device_info.knee_cpr_x10 = (uint32_t)v[14];
        f->u.device_info.sensor_rate_hz = (uint16_t)v[15];
        f->u.device_info.watchdog_ms = (uint16_t)v[16];
        break;
    case HP_KIND_HEARTBEAT:
        f->u.heartbeat.t_us = (uint32_t)v[0];
        f->u.heartbeat.state = (uint16_t)v[1];
        break;
    default:
        f->u.estop.engage = (uint16_t)v[0];
        break;
    }
}

static int hexval(int c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

int main(void)
{
    static char line[1 << 16];
    hp_frame_t f;
    hp_decoder_t dec;
    hp_watchdog_t wd;
    hp_byte_t out[HP_MAX_WIRE_LEN];
    int16_t mv[2];
    hp_watchdog_init(&wd, 50000ul);
    while (fgets(line, sizeof line, stdin)) {
        if (line[0] == 'E') {
            uint16_t n, i;
            split(line + 1, vals, 64);
            build(&f, vals);
            n = hp_encode(&f, out, (uint16_t)sizeof(out) / (uint16_t)sizeof(out[0]));
            printf("H ");
            for (i = 0; i < n; i++) {
                printf("%02x", (unsigned)(out[i] & 0xFFu));
            }
            printf("\n");
        } else if (line[0] == 'D') {
            char *p = line + 1;
            const hp_stats_t *s = &dec.stats;
            hp_decoder_init(&dec);
            while (*p == ' ') p++;
            while (hexval(p[0]) >= 0 && hexval(p[1]) >= 0) {
                hp_byte_t b = (hp_byte_t)(hexval(p[0]) * 16 + hexval(p[1]));
                int r = hp_decoder_push(&dec, b, &f);
                if (r == HP_FRAME) {
                    print_frame(&f);
                } else if (r < 0) {
                    printf("X %d\n", r);
                }
                p += 2;
            }
            printf("S %lu %lu %lu %lu %lu %lu %lu %lu\n", (unsigned long)s->frames,
                   (unsigned long)s->cobs, (unsigned long)s->crc, (unsigned long)s->truncated,
                   (unsigned long)s->oversized, (unsigned long)s->malformed,
                   (unsigned long)s->lost, (unsigned long)s->seq_resets);
        } else if (line[0] == 'W') {
            split(line + 2, vals, 8);
            switch (line[1]) {
            case 'I': hp_watchdog_init(&wd, (uint32_t)vals[0]); break;
            case 'S': printf("M %u\n", (unsigned)hp_watchdog_set_ms(&wd, (uint16_t)vals[0])); break;
            case 'C': {
                hp_command_t c;
                c.host_time_us = 0u;
                c.flags = (uint16_t)vals[2];
                c.hip_mv = (int16_t)vals[3];
                c.knee_mv = (int16_t)vals[4];
                hp_watchdog_command(&wd, &c, (uint16_t)vals[1], (uint32_t)vals[0]);
                break;
            }
            case 'E': hp_watchdog_estop(&wd, (uint16_t)vals[0]); break;
            case 'O':
                hp_watchdog_output(&wd, (uint32_t)vals[0], (uint16_t)vals[1], mv);
                printf("O %d %d %u\n", (int)mv[0], (int)mv[1], (unsigned)hp_watchdog_status(&wd));
                break;
            default: break;
            }
        }
        fflush(stdout);
    }
    return 0;
}
