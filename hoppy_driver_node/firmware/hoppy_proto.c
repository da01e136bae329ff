/* hoppy_proto.c - HOPPY serial protocol v1, microcontroller side. See hoppy_proto.h. */
#include "hoppy_proto.h"

#define HP_B(x) ((hp_byte_t)((x) & 0xFFu))

uint16_t hp_crc16(const hp_byte_t *data, uint16_t n)
{
    uint16_t crc = 0xFFFFu;
    uint16_t i;
    int bit;
    for (i = 0; i < n; i++) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)(data[i] & 0xFFu) << 8));
        for (bit = 0; bit < 8; bit++) {
            if (crc & 0x8000u) {
                crc = (uint16_t)(((uint16_t)(crc << 1) ^ 0x1021u) & 0xFFFFu);
            } else {
                crc = (uint16_t)((crc << 1) & 0xFFFFu);
            }
        }
    }
    return crc;
}

uint16_t hp_payload_len(uint16_t kind)
{
    switch (kind) {
    case HP_KIND_SENSOR: return 26u;
    case HP_KIND_COMMAND: return 9u;
    case HP_KIND_HELLO: return 6u;
    case HP_KIND_DEVICE_INFO: return 28u;
    case HP_KIND_HEARTBEAT: return 5u;
    case HP_KIND_ESTOP: return 1u;
    default: return 0u;
    }
}

/* Little-endian writers and readers over hp_byte_t buffers. */
static uint16_t put8(hp_byte_t *b, uint16_t i, uint32_t v)
{
    b[i] = HP_B(v);
    return (uint16_t)(i + 1u);
}
static uint16_t put16(hp_byte_t *b, uint16_t i, uint32_t v)
{
    i = put8(b, i, v);
    return put8(b, i, v >> 8);
}
static uint16_t put32(hp_byte_t *b, uint16_t i, uint32_t v)
{
    i = put16(b, i, v & 0xFFFFul);
    return put16(b, i, (v >> 16) & 0xFFFFul);
}
static uint16_t get8(const hp_byte_t *b, uint16_t i) { return (uint16_t)(b[i] & 0xFFu); }
static uint16_t get16(const hp_byte_t *b, uint16_t i)
{
    return (uint16_t)(get8(b, i) | (uint16_t)(get8(b, (uint16_t)(i + 1u)) << 8));
}
static uint32_t get32(const hp_byte_t *b, uint16_t i)
{
    return (uint32_t)get16(b, i) | ((uint32_t)get16(b, (uint16_t)(i + 2u)) << 16);
}
/* Two's complement conversions without implementation-defined casts. */
static int16_t to_i16(uint16_t v)
{
    return (v & 0x8000u) ? (int16_t)(-(int16_t)(0x7FFFu - (v & 0x7FFFu)) - 1) : (int16_t)v;
}
static int32_t to_i32(uint32_t v)
{
    return (v & 0x80000000ul) ? (int32_t)(-(int32_t)(0x7FFFFFFFul - (v & 0x7FFFFFFFul)) - 1)
                              : (int32_t)v;
}
static uint16_t from_i16(int16_t v) { return (uint16_t)((uint32_t)(int32_t)v & 0xFFFFu); }
static uint32_t from_i32(int32_t v)
{
    return v < 0 ? (uint32_t)(0xFFFFFFFFul - (uint32_t)(-(v + 1))) : (uint32_t)v;
}

static uint16_t write_payload(const hp_frame_t *f, hp_byte_t *b, uint16_t i)
{
    uint16_t k;
    switch (f->kind) {
    case HP_KIND_SENSOR: {
        const hp_sensor_t *s = &f->u.sensor;
        i = put32(b, i, s->t_us);
        i = put32(b, i, from_i32(s->hip_counts));
        i = put32(b, i, from_i32(s->knee_counts));
        i = put16(b, i, from_i16(s->hip_current_ma));
        i = put16(b, i, from_i16(s->knee_current_ma));
        i = put16(b, i, s->contact_adc);
        i = put8(b, i, s->status);
        i = put8(b, i, s->faults);
        i = put16(b, i, s->cmd_seq);
        i = put32(b, i, s->cmd_host_time_us);
        break;
    }
    case HP_KIND_COMMAND:
        i = put32(b, i, f->u.command.host_time_us);
        i = put16(b, i, from_i16(f->u.command.hip_mv));
        i = put16(b, i, from_i16(f->u.command.knee_mv));
        i = put8(b, i, f->u.command.flags);
        break;
    case HP_KIND_HELLO:
        i = put32(b, i, f->u.hello.host_time_us);
        i = put16(b, i, f->u.hello.watchdog_ms);
        break;
    case HP_KIND_DEVICE_INFO:
        i = put32(b, i, f->u.device_info.t_us);
        for (k = 0; k < HP_FIRMWARE_ID_LEN; k++) {
            i = put8(b, i, f->u.device_info.firmware_id[k]);
        }
        i = put32(b, i, f->u.device_info.hip_cpr_x10);
        i = put32(b, i, f->u.device_info.knee_cpr_x10);
        i = put16(b, i, f->u.device_info.sensor_rate_hz);
        i = put16(b, i, f->u.device_info.watchdog_ms);
        break;
    case HP_KIND_HEARTBEAT:
        i = put32(b, i, f->u.heartbeat.t_us);
        i = put8(b, i, f->u.heartbeat.state);
        break;
    case HP_KIND_ESTOP:
        i = put8(b, i, f->u.estop.engage);
        break;
    default:
        break;
    }
    return i;
}

static void read_payload(hp_frame_t *f, const hp_byte_t *b)
{
    uint16_t i = HP_HEADER_LEN;
    uint16_t k;
    switch (f->kind) {
    case HP_KIND_SENSOR: {
        hp_sensor_t *s = &f->u.sensor;
        s->t_us = get32(b, i);
        s->hip_counts = to_i32(get32(b, (uint16_t)(i + 4u)));
        s->knee_counts = to_i32(get32(b, (uint16_t)(i + 8u)));
        s->hip_current_ma = to_i16(get16(b, (uint16_t)(i + 12u)));
        s->knee_current_ma = to_i16(get16(b, (uint16_t)(i + 14u)));
        s->contact_adc = get16(b, (uint16_t)(i + 16u));
        s->status = get8(b, (uint16_t)(i + 18u));
        s->faults = get8(b, (uint16_t)(i + 19u));
        s->cmd_seq = get16(b, (uint16_t)(i + 20u));
        s->cmd_host_time_us = get32(b, (uint16_t)(i + 22u));
        break;
    }
    case HP_KIND_COMMAND:
        f->u.command.host_time_us = get32(b, i);
        f->u.command.hip_mv = to_i16(get16(b, (uint16_t)(i + 4u)));
        f->u.command.knee_mv = to_i16(get16(b, (uint16_t)(i + 6u)));
        f->u.command.flags = get8(b, (uint16_t)(i + 8u));
        break;
    case HP_KIND_HELLO:
        f->u.hello.host_time_us = get32(b, i);
        f->u.hello.watchdog_ms = get16(b, (uint16_t)(i + 4u));
        break;
    case HP_KIND_DEVICE_INFO:
        f->u.device_info.t_us = get32(b, i);
        for (k = 0; k < HP_FIRMWARE_ID_LEN; k++) {
            f->u.device_info.firmware_id[k] = HP_B(get8(b, (uint16_t)(i + 4u + k)));
        }
        f->u.device_info.hip_cpr_x10 = get32(b, (uint16_t)(i + 16u));
        f->u.device_info.knee_cpr_x10 = get32(b, (uint16_t)(i + 20u));
        f->u.device_info.sensor_rate_hz = get16(b, (uint16_t)(i + 24u));
        f->u.device_info.watchdog_ms = get16(b, (uint16_t)(i + 26u));
        break;
    case HP_KIND_HEARTBEAT:
        f->u.heartbeat.t_us = get32(b, i);
        f->u.heartbeat.state = get8(b, (uint16_t)(i + 4u));
        break;
    default: /* HP_KIND_ESTOP */
        f->u.estop.engage = get8(b, i);
        break;
    }
}

uint16_t hp_encode(const hp_frame_t *f, hp_byte_t *out, uint16_t cap)
{
    hp_byte_t raw[HP_MAX_RAW_LEN];
    uint16_t n, crc, i, o, code_idx;
    uint16_t code;
    uint16_t plen = hp_payload_len(f->kind);
    if (plen == 0u) {
        return 0u;
    }
    n = put8(raw, 0u, HP_PROTOCOL_VERSION);
    n = put8(raw, n, f->kind);
    n = put16(raw, n, f->seq);
    n = write_payload(f, raw, n);
    crc = hp_crc16(raw, n);
    n = put16(raw, n, crc);
    /* COBS: n <= 34 < 254, so at most one code byte per zero plus one, and a delimiter. */
    if ((uint32_t)cap < (uint32_t)n + 2u) {
        return 0u;
    }
    code_idx = 0u;
    o = 1u;
    code = 1u;
    for (i = 0; i < n; i++) {
        if ((raw[i] & 0xFFu) == 0u) {
            out[code_idx] = HP_B(code);
            code_idx = o++;
            code = 1u;
        } else {
            out[o++] = HP_B(raw[i]);
            code++;
        }
    }
    out[code_idx] = HP_B(code);
    out[o++] = 0u;
    return o;
}

void hp_encoder_init(hp_encoder_t *e) { e->next_seq = 0u; }

uint16_t hp_encoder_encode(hp_encoder_t *e, hp_frame_t *f, hp_byte_t *out, uint16_t cap)
{
    uint16_t n;
    f->seq = e->next_seq;
    n = hp_encode(f, out, cap);
    if (n != 0u) {
        e->next_seq = (uint16_t)((e->next_seq + 1u) & 0xFFFFu);
    }
    return n;
}

void hp_decoder_init(hp_decoder_t *d) { memset(d, 0, sizeof(*d)); }

static int decode_block(hp_decoder_t *d, hp_frame_t *out)
{
    hp_byte_t raw[HP_MAX_ENCODED_LEN];
    uint16_t i = 0u, n = 0u, k, code, plen, kind, seq, gap;
    while (i < d->len) {
        code = (uint16_t)(d->block[i] & 0xFFu);
        if (code == 0u || (uint32_t)i + code > d->len) {
            d->stats.cobs++;
            return HP_ERR_COBS;
        }
        for (k = 1u; k < code; k++) {
            raw[n++] = d->block[i + k];
        }
        i = (uint16_t)(i + code);
        if (code != 0xFFu && i < d->len) {
            raw[n++] = 0u;
        }
    }
    if (n < HP_HEADER_LEN + HP_CRC_LEN) {
        d->stats.truncated++;
        return HP_ERR_TRUNCATED;
    }
    if (hp_crc16(raw, (uint16_t)(n - HP_CRC_LEN)) != get16(raw, (uint16_t)(n - HP_CRC_LEN))) {
        d->stats.crc++;
        return HP_ERR_CRC;
    }
    if (get8(raw, 0u) != HP_PROTOCOL_VERSION) {
        d->stats.malformed++;
        return HP_ERR_VERSION;
    }
    kind = get8(raw, 1u);
    plen = hp_payload_len(kind);
    if (plen == 0u) {
        d->stats.malformed++;
        return HP_ERR_KIND;
    }
    if ((uint16_t)(n - HP_HEADER_LEN - HP_CRC_LEN) != plen) {
        if ((uint16_t)(n - HP_HEADER_LEN - HP_CRC_LEN) < plen) {
            d->stats.truncated++;
        } else {
            d->stats.malformed++;
        }
        return HP_ERR_LENGTH;
    }
    seq = get16(raw, 2u);
    if (d->have_seq) {
        gap = (uint16_t)((seq - (uint16_t)(d->last_seq + 1u)) & 0xFFFFu);
        if (gap < 0x8000u) {
            d->stats.lost += gap;
        } else {
            d->stats.seq_resets++;
        }
    }
    d->have_seq = 1u;
    d->last_seq = seq;
    out->kind = kind;
    out->seq = seq;
    read_payload(out, raw);
    d->stats.frames++;
    return HP_FRAME;
}

int hp_decoder_push(hp_decoder_t *d, hp_byte_t byte, hp_frame_t *out)
{
    int r;
    uint16_t b = (uint16_t)(byte & 0xFFu);
    if (b == 0u) {
        if (d->discarding) {
            d->discarding = 0u;
            d->len = 0u;
            return HP_NONE;
        }
        if (d->len == 0u) {
            return HP_NONE;
        }
        r = decode_block(d, out);
        d->len = 0u;
        return r;
    }
    if (d->discarding) {
        return HP_NONE;
    }
    if (d->len >= HP_MAX_ENCODED_LEN) {
        d->discarding = 1u;
        d->len = 0u;
        d->stats.oversized++;
        return HP_ERR_OVERSIZED;
    }
    d->block[d->len++] = HP_B(b);
    return HP_NONE;
}

void hp_watchdog_init(hp_watchdog_t *w, uint32_t timeout_us)
{
    memset(w, 0, sizeof(*w));
    w->timeout_us = timeout_us;
    w->tripped = 1u;
}

uint16_t hp_watchdog_set_ms(hp_watchdog_t *w, uint16_t watchdog_ms)
{
    uint16_t ms = watchdog_ms;
    if (ms != 0u) {
        if (ms < HP_WATCHDOG_MIN_MS) {
            ms = HP_WATCHDOG_MIN_MS;
        }
        if (ms > HP_WATCHDOG_MAX_MS) {
            ms = HP_WATCHDOG_MAX_MS;
        }
        w->timeout_us = (uint32_t)ms * 1000ul;
    }
    return (uint16_t)(w->timeout_us / 1000ul);
}

static int16_t clamp_mv(int16_t v)
{
    if (v > HP_MAX_MV) {
        return HP_MAX_MV;
    }
    if (v < -HP_MAX_MV) {
        return -HP_MAX_MV;
    }
    return v;
}

void hp_watchdog_command(hp_watchdog_t *w, const hp_command_t *c, uint16_t seq, uint32_t now_us)
{
    w->last_cmd_us = now_us;
    w->have_cmd = 1u;
    w->enabled = (uint16_t)((c->flags & HP_CMD_ENABLE) ? 1u : 0u);
    w->cmd_mv[0] = clamp_mv(c->hip_mv);
    w->cmd_mv[1] = clamp_mv(c->knee_mv);
    w->last_seq = seq;
    w->last_host_time_us = c->host_time_us;
}

void hp_watchdog_estop(hp_watchdog_t *w, uint16_t engage)
{
    w->estop = (uint16_t)(engage ? 1u : 0u);
    w->enabled = 0u; /* after a release, outputs stay zero until the next enabled command */
}

void hp_watchdog_output(hp_watchdog_t *w, uint32_t now_us, uint16_t faults, int16_t out_mv[2])
{
    uint32_t age = (uint32_t)((now_us - w->last_cmd_us) & 0xFFFFFFFFul);
    w->tripped = (uint16_t)((!w->have_cmd || age > w->timeout_us) ? 1u : 0u);
    if (w->tripped) {
        w->have_cmd = 0u; /* a late command after a trip must be a new one */
    }
    w->faulted = (uint16_t)((faults & 0xFFu) != 0u ? 1u : 0u);
    if (w->tripped || w->estop || !w->enabled || w->faulted) {
        out_mv[0] = 0;
        out_mv[1] = 0;
        return;
    }
    out_mv[0] = w->cmd_mv[0];
    out_mv[1] = w->cmd_mv[1];
}

uint16_t hp_watchdog_status(const hp_watchdog_t *w)
{
    uint16_t s = 0u;
    if (w->enabled && !w->tripped && !w->estop && !w->faulted) {
        s |= HP_STATUS_ENABLED;
    }
    if (w->tripped) {
        s |= HP_STATUS_WATCHDOG;
    }
    if (w->estop) {
        s |= HP_STATUS_ESTOP;
    }
    return s;
}
