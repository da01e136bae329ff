/*
 * hoppy_proto.h - HOPPY serial protocol v1, microcontroller side (see ../PROTOCOL.md).
 *
 * Portable C99: no malloc, nothing from libc beyond <stdint.h> and <string.h>.
 * Works where a char is 16 bits (TI C2000): every byte is a hp_byte_t holding a value
 * 0..255; the module masks with 0xFF wherever it reads or writes one, so a hp_byte_t of
 * 16 bits (HP_BYTE_T=uint16_t, or the default uint_least8_t on C2000) is fine.
 */
#ifndef HOPPY_PROTO_H
#define HOPPY_PROTO_H

#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The type of one byte on the wire. uint_least8_t is 8 bits on a PC, 16 on C2000. */
#ifndef HP_BYTE_T
#define HP_BYTE_T uint_least8_t
#endif
typedef HP_BYTE_T hp_byte_t;

#define HP_PROTOCOL_VERSION 1u
#define HP_HEADER_LEN 4u
#define HP_CRC_LEN 2u
#define HP_MAX_PAYLOAD_LEN 28u
#define HP_MAX_RAW_LEN (HP_HEADER_LEN + HP_MAX_PAYLOAD_LEN + HP_CRC_LEN)
/* Largest stuffed frame without the delimiter; longer runs are dropped. */
#define HP_MAX_ENCODED_LEN (HP_MAX_RAW_LEN + 1u)
/* Largest wire frame including the 0x00 delimiter: size your TX buffer with this. */
#define HP_MAX_WIRE_LEN (HP_MAX_ENCODED_LEN + 1u)
#define HP_FIRMWARE_ID_LEN 12u
/* Baud rate the host uses by default (PROTOCOL.md section 4). */
#define HP_BAUD_DEFAULT 921600ul
/* Supply voltage limit for the command clamp, millivolts. */
#ifndef HP_MAX_MV
#define HP_MAX_MV 12000
#endif
/* Watchdog timeout bounds, milliseconds. */
#define HP_WATCHDOG_MIN_MS 5u
#define HP_WATCHDOG_MAX_MS 1000u
#define HP_WATCHDOG_DEFAULT_MS 50u

/* Frame kinds. */
#define HP_KIND_SENSOR 0x01u
#define HP_KIND_COMMAND 0x02u
#define HP_KIND_HELLO 0x10u
#define HP_KIND_DEVICE_INFO 0x11u
#define HP_KIND_HEARTBEAT 0x20u
#define HP_KIND_ESTOP 0x30u

/* Sensor status bits. */
#define HP_STATUS_CONTACT_SWITCH 0x01u
#define HP_STATUS_ENABLED 0x02u
#define HP_STATUS_WATCHDOG 0x04u
#define HP_STATUS_ESTOP 0x08u
#define HP_STATUS_RX_ERROR 0x10u
/* Sensor fault bits: any set forces the outputs to zero. */
#define HP_FAULT_HIP_OVERCURRENT 0x01u
#define HP_FAULT_KNEE_OVERCURRENT 0x02u
#define HP_FAULT_HIP_DRIVER 0x04u
#define HP_FAULT_KNEE_DRIVER 0x08u
#define HP_FAULT_ENCODER 0x10u
#define HP_FAULT_SUPPLY 0x20u
/* Command flag bits. */
#define HP_CMD_ENABLE 0x01u

typedef struct {
    uint32_t t_us;
    int32_t hip_counts;
    int32_t knee_counts;
    int16_t hip_current_ma;
    int16_t knee_current_ma;
    uint16_t contact_adc;
    uint16_t status; /* 0..255 */
    uint16_t faults; /* 0..255 */
    uint16_t cmd_seq;
    uint32_t cmd_host_time_us;
} hp_sensor_t;

typedef struct {
    uint32_t host_time_us;
    int16_t hip_mv;
    int16_t knee_mv;
    uint16_t flags; /* 0..255 */
} hp_command_t;

typedef struct {
    uint32_t host_time_us;
    uint16_t watchdog_ms;
} hp_hello_t;

typedef struct {
    uint32_t t_us;
    hp_byte_t firmware_id[HP_FIRMWARE_ID_LEN];
    uint32_t hip_cpr_x10;
    uint32_t knee_cpr_x10;
    uint16_t sensor_rate_hz;
    uint16_t watchdog_ms;
} hp_device_info_t;

typedef struct {
    uint32_t t_us;
    uint16_t state; /* 0 idle, 1 streaming */
} hp_heartbeat_t;

typedef struct {
    uint16_t engage; /* 1 engage, 0 release */
} hp_estop_t;

typedef struct {
    uint16_t kind; /* HP_KIND_* */
    uint16_t seq;
    union {
        hp_sensor_t sensor;
        hp_command_t command;
        hp_hello_t hello;
        hp_device_info_t device_info;
        hp_heartbeat_t heartbeat;
        hp_estop_t estop;
    } u;
} hp_frame_t;

/* CRC-16/CCITT-FALSE over n bytes. */
uint16_t hp_crc16(const hp_byte_t *data, uint16_t n);

/* Payload length of a kind, 0 if unknown. */
uint16_t hp_payload_len(uint16_t kind);

/* Encodes f as a complete wire frame (COBS + 0x00) into out (capacity cap; HP_MAX_WIRE_LEN
 * always suffices). Returns the number of bytes written, 0 for an unknown kind or a short
 * buffer. */
uint16_t hp_encode(const hp_frame_t *f, hp_byte_t *out, uint16_t cap);

/* Encoder that numbers frames: fills f->seq and increments. */
typedef struct {
    uint16_t next_seq;
} hp_encoder_t;
void hp_encoder_init(hp_encoder_t *e);
uint16_t hp_encoder_encode(hp_encoder_t *e, hp_frame_t *f, hp_byte_t *out, uint16_t cap);

/* Decoder counters (cumulative). */
typedef struct {
    uint32_t frames;
    uint32_t cobs;
    uint32_t crc;
    uint32_t truncated;
    uint32_t oversized;
    uint32_t malformed;
    uint32_t lost;
    uint32_t seq_resets;
} hp_stats_t;

typedef struct {
    hp_byte_t block[HP_MAX_ENCODED_LEN];
    uint16_t len;
    uint16_t discarding;
    uint16_t have_seq;
    uint16_t last_seq;
    hp_stats_t stats;
} hp_decoder_t;

/* hp_decoder_push results. */
#define HP_NONE 0
#define HP_FRAME 1
#define HP_ERR_COBS (-1)
#define HP_ERR_TRUNCATED (-2)
#define HP_ERR_CRC (-3)
#define HP_ERR_VERSION (-4)
#define HP_ERR_KIND (-5)
#define HP_ERR_LENGTH (-6)
#define HP_ERR_OVERSIZED (-7)

void hp_decoder_init(hp_decoder_t *d);
/* Feeds one received byte. Returns HP_FRAME when *out holds a new valid frame, HP_NONE when
 * more bytes are needed, or a negative HP_ERR_* for a rejected frame (already counted). */
int hp_decoder_push(hp_decoder_t *d, hp_byte_t byte, hp_frame_t *out);

/* Command watchdog and output gate: zero volts unless a valid, enabled command arrived
 * within the timeout, no e-stop is latched and no fault is present. */
typedef struct {
    uint32_t timeout_us;
    uint32_t last_cmd_us;
    int16_t cmd_mv[2];
    uint16_t have_cmd;
    uint16_t enabled;
    uint16_t estop;
    uint16_t tripped;
    uint16_t faulted;
    uint16_t last_seq;
    uint32_t last_host_time_us;
} hp_watchdog_t;

void hp_watchdog_init(hp_watchdog_t *w, uint32_t timeout_us);
/* Sets the timeout from a Hello's watchdog_ms (0 keeps it; clamped to MIN..MAX). Returns the
 * timeout in force, ms. */
uint16_t hp_watchdog_set_ms(hp_watchdog_t *w, uint16_t watchdog_ms);
/* Records a received command (volts clamped to +-HP_MAX_MV). Commands received while the
 * e-stop is latched are recorded but not applied. */
void hp_watchdog_command(hp_watchdog_t *w, const hp_command_t *c, uint16_t seq, uint32_t now_us);
/* Engages (1) or releases (0) the latched e-stop. After a release the outputs stay zero
 * until the next command with enable. */
void hp_watchdog_estop(hp_watchdog_t *w, uint16_t engage);
/* The voltages to apply now (millivolts), given the live fault bits. Call every control tick. */
void hp_watchdog_output(hp_watchdog_t *w, uint32_t now_us, uint16_t faults, int16_t out_mv[2]);
/* HP_STATUS_ENABLED / _WATCHDOG / _ESTOP bits as of the last hp_watchdog_output. */
uint16_t hp_watchdog_status(const hp_watchdog_t *w);

#ifdef __cplusplus
}
#endif

#endif /* HOPPY_PROTO_H */
