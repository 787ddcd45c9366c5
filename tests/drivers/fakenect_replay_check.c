/* Replays a recording through libfreenect's own API and checks every depth frame against the
 * bytes of its file. Run as: fakenect DIR fm_fakenect_replay_check DIR
 * Uses only libfreenect and the C library, so it proves that our recordings are what fakenect
 * (and so any libfreenect program) expects. Prints "N passed, M failed". */
#include <libfreenect.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 640
#define H 480
#define MAX_FRAMES 100000

static char frame_paths[1024][512];
static int n_frames, received, failed;
static const char* dir;

static int load_index(void) {
  char path[600];
  snprintf(path, sizeof path, "%s/INDEX.txt", dir);
  FILE* f = fopen(path, "r");
  if (!f) return -1;
  char line[512];
  while (fgets(line, sizeof line, f) && n_frames < 1024) {
    line[strcspn(line, "\r\n")] = 0;
    if (line[0] == 'd') snprintf(frame_paths[n_frames++], sizeof frame_paths[0], "%s/%s", dir, line);
  }
  fclose(f);
  return n_frames > 0 ? 0 : -1;
}

static void depth_cb(freenect_device* dev, void* depth, uint32_t timestamp) {
  (void)dev;
  (void)timestamp;
  if (received >= n_frames) return;
  static unsigned char file[W * H * 2 + 64];
  FILE* f = fopen(frame_paths[received], "rb");
  size_t got = f ? fread(file, 1, sizeof file, f) : 0;
  if (f) fclose(f);
  const char* header = "P5 640 480 65535\n";
  size_t hl = strlen(header);
  int same = got == hl + W * H * 2 && memcmp(file + hl, depth, W * H * 2) == 0;
  if (!same) {
    printf("frame %d: bytes differ from %s\n", received, frame_paths[received]);
    ++failed;
  }
  ++received;
}

int main(int argc, char** argv) {
  if (argc != 2 && !(argc == 3 && strcmp(argv[2], "accel") == 0)) {
    fprintf(stderr, "usage: fakenect DIR %s DIR [accel]\n", argv[0]);
    return 2;
  }
  const int want_accel = argc == 3;
  dir = argv[1];
  if (load_index() != 0) {
    fprintf(stderr, "cannot read %s/INDEX.txt\n", dir);
    return 2;
  }
  freenect_context* ctx;
  freenect_device* dev;
  if (freenect_init(&ctx, NULL) < 0 || freenect_open_device(ctx, &dev, 0) < 0) {
    fprintf(stderr, "libfreenect: no device (run under the fakenect wrapper)\n");
    return 2;
  }
  freenect_set_depth_mode(dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT));
  freenect_set_depth_callback(dev, depth_cb);
  freenect_start_depth(dev);
  for (int i = 0; received < n_frames && i < 4 * n_frames + 16; ++i) {
    if (freenect_process_events(ctx) < 0) break;
  }
  freenect_stop_depth(dev);
  if (want_accel) {
    /* fakenect takes an a-file only if it is exactly a freenect_raw_tilt_state; then the tilt
       state holds its counts: about 819 per g in all (1 g at rest). */
    freenect_update_tilt_state(dev);
    freenect_raw_tilt_state* st = freenect_get_tilt_state(dev);
    const double x = st->accelerometer_x, y = st->accelerometer_y, z = st->accelerometer_z;
    const double g = x * x + y * y + z * z;
    if (g < 790.0 * 790.0 || g > 850.0 * 850.0) {
      printf("accelerometer (%g, %g, %g) is not 1 g: fakenect did not take the a-files\n", x, y, z);
      ++failed;
    }
  }
  freenect_close_device(dev);
  freenect_shutdown(ctx);
  if (received != n_frames) {
    printf("received %d of %d frames\n", received, n_frames);
    failed += n_frames - received;
  }
  printf("%d passed, %d failed\n", received - failed < 0 ? 0 : received - failed, failed);
  return failed == 0 ? 0 : 1;
}
