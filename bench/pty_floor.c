/* The protocol 1.0 bus cycle of bench/dynamixel.py with no Python in the chain (and, in "block" and
 * "poll" modes, none in the client either).
 *
 * The chain, on the master side of a pty, reads protocol 1.0 frames and
 * models wire time as Conductor's emulator does: a frame occupies the line for
 * its length at 1 Mbps counted from when its first byte is read (or when the
 * line is free), and a READ's reply is written when its last byte would have
 * arrived. It busy-waits those times. A READ (instruction 0x02) is answered by
 * a valid status frame (no error, zero data) of the size asked for; anything
 * else (SYNC_WRITE, broadcasts) gets no reply. Checksums are not checked.
 *
 *   pty_floor CYCLES SERVOS GOAL_BYTES READ_BYTES block|poll|serve|turns
 *
 * "block" and "poll" fork a C client that runs CYCLES cycles of one SYNC_WRITE
 * of GOAL_BYTES to SERVOS servos, then one READ of READ_BYTES per servo,
 * waiting in read() ("block") or spinning on non-blocking reads on both sides
 * ("poll"); they print the median and mean cycle time in microseconds.
 * "turns" forks the same chain and blocking client, then for every line N it
 * reads on stdin runs N cycles and prints their N cycle times in microseconds
 * on one line, until stdin closes: a benchmark gives it its turn among other
 * clients, so a load change hits them alike (CYCLES is ignored).
 * "serve" runs the chain alone, blocking, and prints its pty path for a
 * client in another process.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#define BYTE_TIME 10e-6 /* 10 bits per byte at 1 Mbps */
#define READ 0x02
#define SYNC_WRITE 0x83
#define BROADCAST 0xFE

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

/* Read exactly n bytes; returns the time the first of them was read. Exits when the peer is gone. */
static double read_exact(int fd, unsigned char *buf, int n) {
    double first = 0.0;
    int got = 0;
    while (got < n) {
        int r = read(fd, buf + got, n - got);
        if (r > 0) {
            if (got == 0) first = now();
            got += r;
        } else if (r == 0 || (errno != EAGAIN && errno != EINTR)) {
            exit(0);
        }
    }
    return first;
}

static void write_all(int fd, const unsigned char *buf, int n) {
    while (n > 0) {
        int w = write(fd, buf, n);
        if (w > 0) {
            buf += w;
            n -= w;
        } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
            perror("pty_floor: write");
            exit(1);
        }
    }
}

/* A protocol 1.0 frame FF FF ID LEN CODE P.. CHK of n bytes, params zero but the first two. */
static void frame(unsigned char *out, int n, unsigned char id, unsigned char code, unsigned char p0, unsigned char p1) {
    unsigned sum = 0;
    memset(out, 0, n);
    out[0] = out[1] = 0xFF;
    out[2] = id;
    out[3] = (unsigned char)(n - 4);
    out[4] = code;
    if (n > 6) out[5] = p0;
    if (n > 7) out[6] = p1;
    for (int i = 2; i < n - 1; i++) sum += out[i];
    out[n - 1] = (unsigned char)~sum;
}

static void chain(int fd) {
    unsigned char buf[300], reply[300];
    double line_free = 0.0;
    for (;;) {
        double t = read_exact(fd, buf, 1);
        if (buf[0] != 0xFF) continue; /* resynchronize on the header */
        read_exact(fd, buf + 1, 3);
        if (buf[1] != 0xFF || buf[3] < 2) continue;
        read_exact(fd, buf + 4, buf[3]);
        int n = 4 + buf[3];
        t = (t > line_free ? t : line_free) + n * BYTE_TIME;
        if (buf[4] == READ && buf[2] != BROADCAST && n >= 8) {
            int size = 6 + buf[6];
            frame(reply, size, buf[2], 0, 0, 0);
            t += size * BYTE_TIME;
            while (now() < t) {
            }
            write_all(fd, reply, size);
        }
        line_free = t;
    }
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Run CYCLES cycles into times[] [s]: one SYNC_WRITE, then one READ per servo, each reply awaited. */
static void cycles_of(int fd, int cycles, int servos, int goal_bytes, int read_bytes, double *times) {
    unsigned char write_frame[300], reads[254][8], reply[300];
    int write_bytes = 8 + servos * (1 + goal_bytes), reply_bytes = 6 + read_bytes;
    frame(write_frame, write_bytes, BROADCAST, SYNC_WRITE, 30, goal_bytes);
    for (int i = 0; i < servos; i++) frame(reads[i], 8, i + 1, READ, 36, read_bytes);
    for (int c = 0; c < cycles; c++) {
        double t0 = now();
        write_all(fd, write_frame, write_bytes);
        for (int i = 0; i < servos; i++) {
            write_all(fd, reads[i], 8);
            read_exact(fd, reply, reply_bytes);
        }
        times[c] = now() - t0;
    }
}

static void client(int fd, int cycles, int servos, int goal_bytes, int read_bytes) {
    double *times = malloc(sizeof(double) * cycles), total = 0.0;
    cycles_of(fd, cycles, servos, goal_bytes, read_bytes, times);
    for (int c = 0; c < cycles; c++) total += times[c];
    qsort(times, cycles, sizeof(double), cmp);
    printf("%.3f %.3f\n", times[cycles / 2] * 1e6, total / cycles * 1e6);
}

static void turns(int fd, int servos, int goal_bytes, int read_bytes) {
    char line[64];
    while (fgets(line, sizeof line, stdin) != NULL) {
        int n = atoi(line);
        if (n < 1) continue;
        double *times = malloc(sizeof(double) * n);
        cycles_of(fd, n, servos, goal_bytes, read_bytes, times);
        for (int c = 0; c < n; c++) printf(c ? " %.3f" : "%.3f", times[c] * 1e6);
        printf("\n");
        fflush(stdout);
        free(times);
    }
}

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: pty_floor CYCLES SERVOS GOAL_BYTES READ_BYTES block|poll|serve|turns\n");
        return 2;
    }
    int cycles = atoi(argv[1]), servos = atoi(argv[2]), goal_bytes = atoi(argv[3]), read_bytes = atoi(argv[4]);
    int poll = strcmp(argv[5], "poll") == 0, serve = strcmp(argv[5], "serve") == 0;
    int taking_turns = strcmp(argv[5], "turns") == 0;
    if (taking_turns) cycles = 1;
    if (cycles < 1 || servos < 1 || servos > 253 || goal_bytes < 1 || read_bytes < 1 ||
        8 + servos * (1 + goal_bytes) > 257 || read_bytes > 250) {
        fprintf(stderr, "pty_floor: sizes out of range (one frame carries at most 253 parameter bytes)\n");
        return 2;
    }
    int master, slave;
    struct termios raw;
    if (openpty(&master, &slave, NULL, NULL, NULL) < 0) {
        perror("pty_floor: openpty");
        return 1;
    }
    tcgetattr(slave, &raw);
    cfmakeraw(&raw);
    tcsetattr(slave, TCSANOW, &raw);
    if (serve) {
        printf("%s\n", ttyname(slave));
        fflush(stdout);
        chain(master);
        return 0;
    }
    pid_t child = fork();
    if (child == 0) {
        close(slave);
        if (poll) fcntl(master, F_SETFL, O_NONBLOCK);
        chain(master);
        return 0;
    }
    close(master);
    if (poll) fcntl(slave, F_SETFL, O_NONBLOCK);
    if (taking_turns)
        turns(slave, servos, goal_bytes, read_bytes);
    else
        client(slave, cycles, servos, goal_bytes, read_bytes);
    kill(child, SIGKILL);
    return 0;
}
