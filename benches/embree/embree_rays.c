/* embree_rays: closest hits of the rays of a mislab ray file against the
 * triangles of a mislab triangle file, traced by Embree (rtcIntersect1,
 * one ray at a time, on one thread), with the hits written in mislab's
 * hits format, so that `mislab bench rays --compare` can check them.
 * File formats: src/cli/rayfile.rs (all little-endian, 16-byte header:
 * 8-byte magic, u64 count). A benchmark tool of mislab;
 * not part of the crate.
 *
 * usage: embree_rays TRIANGLES RAYS [HITS_OUT] [ROUNDS] [low|medium|high]
 */
#include <embree3/rtcore.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Reads a whole mislab file: checks the magic, returns the records
 * (count * words 4-byte words) and sets *count. */
static float *read_records(const char *path, const char *magic, size_t words, uint64_t *count) {
    FILE *f = fopen(path, "rb");
    if (!f) { fprintf(stderr, "cannot open %s\n", path); exit(1); }
    char head[8];
    if (fread(head, 1, 8, f) != 8 || memcmp(head, magic, 8) != 0) {
        fprintf(stderr, "%s: not a %.8s file\n", path, magic); exit(1);
    }
    if (fread(count, 8, 1, f) != 1) { fprintf(stderr, "%s: short header\n", path); exit(1); }
    size_t n = (size_t)*count * words;
    float *data = malloc(n * sizeof(float) + 16);
    if (!data || fread(data, sizeof(float), n, f) != n) {
        fprintf(stderr, "%s: fewer records than the header says\n", path); exit(1);
    }
    fclose(f);
    return data;
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* CPU time of this thread (unaffected by time spent descheduled). */
static double cpu_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s TRIANGLES RAYS [HITS_OUT] [ROUNDS] [low|medium|high]\n", argv[0]);
        return 2;
    }
    const char *hits_out = argc > 3 && strcmp(argv[3], "-") != 0 ? argv[3] : NULL;
    int rounds = argc > 4 ? atoi(argv[4]) : 1;
    if (rounds < 1) rounds = 1;
    enum RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM;
    if (argc > 5 && strcmp(argv[5], "high") == 0) quality = RTC_BUILD_QUALITY_HIGH;
    if (argc > 5 && strcmp(argv[5], "low") == 0) quality = RTC_BUILD_QUALITY_LOW;

    uint64_t n_tri, n_ray;
    float *tri = read_records(argv[1], "MLTRIS01", 9, &n_tri);
    float *ray = read_records(argv[2], "MLRAYS01", 6, &n_ray);

    RTCDevice dev = rtcNewDevice("threads=1");
    if (!dev) { fprintf(stderr, "rtcNewDevice failed\n"); return 1; }
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, quality);
    RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, quality);
    /* Unshared vertices: triangle k uses vertices 3k, 3k+1, 3k+2. */
    float *v = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                       3 * sizeof(float), 3 * n_tri);
    unsigned *idx = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                            3 * sizeof(unsigned), n_tri);
    memcpy(v, tri, 9 * sizeof(float) * n_tri);
    for (uint64_t k = 0; k < 3 * n_tri; k++) idx[k] = (unsigned)k;
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    double t0 = now_s();
    rtcCommitScene(scene);
    double build_s = now_s() - t0;

    float *t_hit = malloc(n_ray * sizeof(float));
    uint32_t *prim = malloc(n_ray * sizeof(uint32_t));
    double best = INFINITY, best_cpu = INFINITY;
    for (int r = 0; r < rounds; r++) {
        double start = now_s(), cpu = cpu_s();
        struct RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (uint64_t k = 0; k < n_ray; k++) {
            const float *q = ray + 6 * k;
            struct RTCRayHit rh;
            rh.ray.org_x = q[0]; rh.ray.org_y = q[1]; rh.ray.org_z = q[2];
            rh.ray.dir_x = q[3]; rh.ray.dir_y = q[4]; rh.ray.dir_z = q[5];
            rh.ray.tnear = 0.0f;
            rh.ray.tfar = INFINITY;
            rh.ray.time = 0.0f;
            rh.ray.mask = 0xFFFFFFFFu;
            rh.ray.id = 0;
            rh.ray.flags = 0;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(scene, &ctx, &rh);
            int hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
            t_hit[k] = hit ? rh.ray.tfar : INFINITY;
            prim[k] = hit ? rh.hit.primID : 0xFFFFFFFFu;
        }
        double s = now_s() - start, c = cpu_s() - cpu;
        if (s < best) best = s;
        if (c < best_cpu) best_cpu = c;
    }
    uint64_t n_hit = 0, id_sum = 0;
    double t_sum = 0.0;
    for (uint64_t k = 0; k < n_ray; k++) {
        if (prim[k] != 0xFFFFFFFFu) { n_hit++; t_sum += t_hit[k]; id_sum += prim[k]; }
    }
    printf("embree   %s: %llu triangles, build %.2f s (quality %s)\n", argv[1],
           (unsigned long long)n_tri, build_s,
           quality == RTC_BUILD_QUALITY_HIGH ? "high" : quality == RTC_BUILD_QUALITY_LOW ? "low" : "medium");
    printf("traced   %llu rays on 1 thread: %.3f M rays/s (%.3f s, fastest of %d); %llu hits, sum t %.6e, sum ids %llu; %.3f M rays per CPU second\n",
           (unsigned long long)n_ray, n_ray / best * 1e-6, best, rounds,
           (unsigned long long)n_hit, t_sum, (unsigned long long)id_sum, n_ray / best_cpu * 1e-6);
    if (hits_out) {
        FILE *f = fopen(hits_out, "wb");
        if (!f) { fprintf(stderr, "cannot create %s\n", hits_out); return 1; }
        fwrite("MLHITS01", 1, 8, f);
        fwrite(&n_ray, 8, 1, f);
        for (uint64_t k = 0; k < n_ray; k++) {
            fwrite(&t_hit[k], 4, 1, f);
            fwrite(&prim[k], 4, 1, f);
        }
        fclose(f);
    }
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
    return 0;
}
