/*
 * claploc.h: the messages of claploc and its UDP datagram forms, in C.
 *
 * Shared memory: every message is the #[repr(C)] struct of
 * shared-types/src/lib.rs, fixed size, integers and floats only, explicit
 * padding, in the byte order of the machine. The iceoryx2 type name of each
 * (with its layout version) is CLAPLOC_<NAME>_TYPE_NAME: a publisher or
 * subscriber in another language must use that name and the struct's size
 * and alignment (8), and the QoS of services/runtime/src/topics.rs.
 *
 * UDP (docs/inputs.md): the binary forms the intake reads, little endian
 * (these structs match the wire only on a little-endian machine, which
 * every supported target is). A datagram is one header struct followed by
 * `count` entries; fill reserved bytes with 0.
 *
 * Checked against the Rust layouts (`claploc layouts`) by a test that
 * compiles a program printing every field's offset and size and the bytes
 * of each UDP form (tools/claploc/tests/c_header.rs).
 *
 * C11 (or C++11 and newer); no other dependency.
 */
#ifndef CLAPLOC_H
#define CLAPLOC_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Capacities. */
#define CLAPLOC_MAX_LANDMARKS 32
#define CLAPLOC_MAX_HYPOTHESES 4096
#define CLAPLOC_MAX_FEET 4
#define CLAPLOC_MAX_REJECT_REASONS 16
#define CLAPLOC_SERVICE_NAME_LEN 24
#define CLAPLOC_MAX_RESET_POSES 4
#define CLAPLOC_MAX_COUNTED 16
#define CLAPLOC_MAX_PARTICLE_SAMPLES 128

/* Odometry status bits (claploc_odometry.status). */
#define CLAPLOC_ODOMETRY_VALID (1u << 0)
#define CLAPLOC_ODOMETRY_FALLEN (1u << 1)
#define CLAPLOC_ODOMETRY_REINITIALISED (1u << 2)

/* Fused pose status bits (claploc_fused_pose.status). */
#define CLAPLOC_POSE_LOCALIZED (1u << 0)
#define CLAPLOC_POSE_ODOMETRY_ONLY (1u << 1)
#define CLAPLOC_POSE_RESET (1u << 2)
#define CLAPLOC_POSE_NOT_LOCALIZED (1u << 3)
#define CLAPLOC_POSE_FALLEN (1u << 4)
#define CLAPLOC_POSE_CANDIDATES (1u << 5)

/* Calibration status bits (claploc_calibration.status). */
#define CLAPLOC_CALIBRATION_ENABLED (1u << 0)
#define CLAPLOC_CALIBRATION_FROZEN (1u << 1)
#define CLAPLOC_CALIBRATION_SCALE_LEARNED (1u << 2)
#define CLAPLOC_CALIBRATION_BEARING_LEARNED (1u << 3)
#define CLAPLOC_CALIBRATION_LATENCY_LEARNED (1u << 4)
#define CLAPLOC_CALIBRATION_TILT_LEARNED (1u << 5)

/* Reset kinds (claploc_reset_request.kind, and the UDP reset's kind). */
#define CLAPLOC_RESET_SET_POSE 1u
#define CLAPLOC_RESET_OWN_HALF 2u
#define CLAPLOC_RESET_GLOBAL 3u
#define CLAPLOC_RESET_FALLEN 4u

/* Landmark labels (claploc_landmark.label). */
#define CLAPLOC_LABEL_L 0u
#define CLAPLOC_LABEL_T 1u
#define CLAPLOC_LABEL_X 2u
#define CLAPLOC_LABEL_G 3u

/* ---- shared-memory messages ---------------------------------------- */

/* Every message starts with it. Times in ns: stamp_ns in the sensor's
 * time base, origin_ns and publish_ns CLOCK_MONOTONIC. */
#define CLAPLOC_HEADER_TYPE_NAME "claploc::HeaderV1"
typedef struct claploc_header {
    uint64_t seq;
    uint64_t stamp_ns;
    uint64_t origin_ns;
    uint64_t publish_ns;
} claploc_header;

/* A planar pose (m, m, rad). */
#define CLAPLOC_POSE2D_TYPE_NAME "claploc::Pose2dV1"
typedef struct claploc_pose2d {
    double x;
    double y;
    double theta;
} claploc_pose2d;

/* claploc/imu: gyro (rad/s) and specific force (m/s^2), body frame. */
#define CLAPLOC_IMU_SAMPLE_TYPE_NAME "claploc::ImuSampleV1"
typedef struct claploc_imu_sample {
    claploc_header header;
    double gyro[3];
    double accel[3];
} claploc_imu_sample;

/* One foot of claploc_leg_kinematics; contact and has_cov 0 or 1. */
#define CLAPLOC_FOOT_TYPE_NAME "claploc::FootV1"
typedef struct claploc_foot {
    uint8_t id;
    uint8_t contact;
    uint8_t has_cov;
    uint8_t _pad[5];
    double pos[3];
    double cov[3];
} claploc_foot;

/* claploc/kinematics: the first `count` feet valid. */
#define CLAPLOC_LEG_KINEMATICS_TYPE_NAME "claploc::LegKinematicsV1"
typedef struct claploc_leg_kinematics {
    claploc_header header;
    uint32_t count;
    uint32_t _pad;
    claploc_foot feet[CLAPLOC_MAX_FEET];
} claploc_leg_kinematics;

/* One detection: label code, confidence in [0, 1], body ground plane (m). */
#define CLAPLOC_LANDMARK_TYPE_NAME "claploc::LandmarkV1"
typedef struct claploc_landmark {
    uint8_t label;
    uint8_t _pad[3];
    float confidence;
    double x;
    double y;
} claploc_landmark;

/* claploc/detections and claploc/landmarks: one camera frame. */
#define CLAPLOC_LANDMARK_FRAME_TYPE_NAME "claploc::LandmarkFrameV2"
typedef struct claploc_landmark_frame {
    claploc_header header;
    uint32_t count;
    uint32_t _pad;
    claploc_landmark landmarks[CLAPLOC_MAX_LANDMARKS];
} claploc_landmark_frame;

/* claploc/odometry: the InEKF's state in its own odometry frame. */
#define CLAPLOC_ODOMETRY_TYPE_NAME "claploc::OdometryV1"
typedef struct claploc_odometry {
    claploc_header header;
    double orientation[4]; /* w, x, y, z */
    double velocity[3];
    double position[3];
    claploc_pose2d planar;
    double planar_cov[9];
    uint32_t status;
    uint32_t _pad;
} claploc_odometry;

/* One pair hypothesis: field-frame pose and weight. */
#define CLAPLOC_HYPOTHESIS_TYPE_NAME "claploc::HypothesisV1"
typedef struct claploc_hypothesis {
    claploc_pose2d pose;
    double weight;
} claploc_hypothesis;

/* claploc/hypotheses: all hypotheses of one frame. */
#define CLAPLOC_HYPOTHESES_TYPE_NAME "claploc::HypothesesV1"
typedef struct claploc_hypotheses {
    claploc_header header;
    uint64_t frame_seq;
    claploc_pose2d odometry_at_frame;
    uint32_t count;
    uint32_t truncated;
    claploc_hypothesis poses[CLAPLOC_MAX_HYPOTHESES];
} claploc_hypotheses;

/* claploc/local-estimate: the local cluster of one frame. */
#define CLAPLOC_LOCAL_ESTIMATE_TYPE_NAME "claploc::LocalEstimateV2"
typedef struct claploc_local_estimate {
    claploc_header header;
    uint64_t frame_seq;
    claploc_pose2d pose;
    double cov[9];
    claploc_pose2d prior;
    uint32_t support;
    uint32_t total;
    uint8_t valid;
    uint8_t observations; /* landmarks the local path used */
    uint8_t fitting;      /* of them, near a map landmark of their class at prior */
    uint8_t _pad[5];
} claploc_local_estimate;

/* claploc/global-estimate: the K-means verifier's answer. */
#define CLAPLOC_GLOBAL_ESTIMATE_TYPE_NAME "claploc::GlobalEstimateV2"
typedef struct claploc_global_estimate {
    claploc_header header;
    claploc_pose2d centroids[2];
    uint32_t support[2];
    uint32_t chosen;
    uint32_t pooled;
    uint8_t valid;
    uint8_t _pad[3];
    uint32_t prior_support;
} claploc_global_estimate;

/* claploc/pose: the fused pose, field frame, CLAPLOC_POSE_* status bits. */
#define CLAPLOC_FUSED_POSE_TYPE_NAME "claploc::FusedPoseV1"
typedef struct claploc_fused_pose {
    claploc_header header;
    claploc_pose2d pose;
    double cov[9];
    uint32_t status;
    uint32_t resets;
} claploc_fused_pose;

/* claploc/reset: kind CLAPLOC_RESET_*, for SET_POSE 1-4 candidate poses
 * and their spread (zeros: the configured one). */
#define CLAPLOC_RESET_REQUEST_TYPE_NAME "claploc::ResetRequestV2"
typedef struct claploc_reset_request {
    claploc_header header;
    uint32_t kind;
    uint32_t count;
    claploc_pose2d poses[CLAPLOC_MAX_RESET_POSES];
    double spread[3];
} claploc_reset_request;

/* claploc/particles: a subsample of fusion's particles (pose, weight). */
#define CLAPLOC_PARTICLES_TYPE_NAME "claploc::ParticlesV1"
typedef struct claploc_particles {
    claploc_header header;
    uint32_t total;
    uint32_t count;
    uint32_t modes;
    uint32_t _pad;
    claploc_hypothesis samples[CLAPLOC_MAX_PARTICLE_SAMPLES];
} claploc_particles;

/* claploc/health: every service at 1 Hz; rejected[] by its reason codes;
 * cpu_ns: the process's CPU time (user + system) since its start. */
#define CLAPLOC_HEALTH_TYPE_NAME "claploc::HealthV2"
typedef struct claploc_health {
    claploc_header header;
    uint8_t service[CLAPLOC_SERVICE_NAME_LEN]; /* ASCII, NUL padded */
    uint64_t cycles;
    uint64_t deadline_misses;
    uint64_t worst_cycle_ns;
    uint64_t recent_worst_cycle_ns;
    uint64_t period_ns;
    uint64_t drops;
    uint64_t rejected[CLAPLOC_MAX_REJECT_REASONS];
    uint64_t rss_bytes;
    uint64_t cpu_ns;
} claploc_health;

/* claploc/truth: the simulator's true pose. */
#define CLAPLOC_TRUTH_POSE_TYPE_NAME "claploc::TruthPoseV1"
typedef struct claploc_truth_pose {
    claploc_header header;
    claploc_pose2d pose;
} claploc_truth_pose;

/* claploc/calibration: the camera's online calibration. Arrays of four:
 * range scale, bearing offset (rad), frame latency (s), tilt left in the
 * ground projection (1/m). */
#define CLAPLOC_CALIBRATION_TYPE_NAME "claploc::CalibrationV2"
typedef struct claploc_calibration {
    claploc_header header;
    double applied[4];
    double applied_std[4];
    double estimate[4];
    double estimate_std[4];
    double sigma_factor;
    uint64_t frames_used;
    uint32_t batches[4];
    uint32_t status; /* CLAPLOC_CALIBRATION_* bits */
    uint32_t _pad;
} claploc_calibration;

/* claploc/progress: a service's counts in a lockstep replay. */
#define CLAPLOC_PROGRESS_TYPE_NAME "claploc::ProgressV1"
typedef struct claploc_progress {
    claploc_header header;
    uint8_t service[CLAPLOC_SERVICE_NAME_LEN];
    uint32_t reads;
    uint32_t writes;
    uint64_t received[CLAPLOC_MAX_COUNTED];
    uint64_t published[CLAPLOC_MAX_COUNTED];
} claploc_progress;

/* ---- UDP datagram forms (little endian) ----------------------------- */

#define CLAPLOC_UDP_FRAME_MAGIC "CLPD"
#define CLAPLOC_UDP_FRAME_VERSION 1u
#define CLAPLOC_UDP_RESET_MAGIC "CLPR"
#define CLAPLOC_UDP_RESET_VERSION 1u
#define CLAPLOC_UDP_IMU_MAGIC "CLPI"
#define CLAPLOC_UDP_IMU_VERSION 1u
#define CLAPLOC_UDP_KINEMATICS_MAGIC "CLPK"
#define CLAPLOC_UDP_KINEMATICS_VERSION 1u

#pragma pack(push, 1)

/* A camera frame: this header, then `count` (at most 32)
 * claploc_udp_landmark; 16 + 21 count bytes. */
typedef struct claploc_udp_frame {
    char magic[4]; /* CLAPLOC_UDP_FRAME_MAGIC, no NUL */
    uint8_t version;
    uint8_t reserved;
    uint16_t count;
    double camera_t; /* s */
} claploc_udp_frame;

/* One detection of a UDP frame (packed: 21 bytes). */
typedef struct claploc_udp_landmark {
    uint8_t label; /* CLAPLOC_LABEL_* */
    float confidence;
    double x; /* m, body ground plane */
    double y;
} claploc_udp_landmark;

/* A reset: this header, then `count` (1-4 for SET_POSE, else 0)
 * claploc_pose2d; 32 + 24 count bytes. */
typedef struct claploc_udp_reset {
    char magic[4]; /* CLAPLOC_UDP_RESET_MAGIC */
    uint8_t version;
    uint8_t kind; /* CLAPLOC_RESET_* */
    uint16_t count;
    double spread[3];
} claploc_udp_reset;

/* An IMU sample: 64 bytes. */
typedef struct claploc_udp_imu {
    char magic[4]; /* CLAPLOC_UDP_IMU_MAGIC */
    uint8_t version;
    uint8_t reserved[3];
    double t; /* s, the sensor's time base */
    double gyro[3]; /* rad/s, body frame */
    double accel[3]; /* m/s^2, body frame */
} claploc_udp_imu;

/* Leg kinematics: this header, then `count` (at most 4) claploc_udp_foot;
 * 16 + 56 count bytes. */
typedef struct claploc_udp_kinematics {
    char magic[4]; /* CLAPLOC_UDP_KINEMATICS_MAGIC */
    uint8_t version;
    uint8_t reserved;
    uint16_t count;
    double t; /* s */
} claploc_udp_kinematics;

/* One foot of UDP kinematics: 56 bytes. */
typedef struct claploc_udp_foot {
    uint8_t id;
    uint8_t contact; /* 0 or 1 */
    uint8_t has_cov; /* 0 or 1: cov is given */
    uint8_t reserved[5];
    double pos[3]; /* m, body frame */
    double cov[3]; /* m^2 */
} claploc_udp_foot;

#pragma pack(pop)

#ifdef __cplusplus
}
#endif

#endif /* CLAPLOC_H */
