# command-line tools; each block builds one tool

# nae-gst-bench (C2): CPU time per frame the noiseawareae element adds to a
# videotestsrc pipeline (a benchmark program; run with GST_PLUGIN_PATH=build/gst).
nae_gst_bench_gst_dep = dependency('gstreamer-1.0', version: '>= 1.20',
  required: get_option('gst'), include_type: 'system')
if nae_gst_bench_gst_dep.found()
  executable('nae-gst-bench', 'nae_gst_bench.cpp',
    dependencies: [nae_gst_bench_gst_dep])
endif

# nae-sim (B): closed-loop simulator + controller runs and metric surface sweeps.
nae_sim_exe = executable('nae-sim', 'nae_sim.cpp', 'nae_sim_bench.cpp',
  dependencies: [nae_sim_dep])

# nae-score (A): score image files with the metric (OpenCV only for decoding).
# These read image files with OpenCV: not built with -Dopencv=disabled.
if have_opencv
  nae_score_exe = executable('nae-score', 'nae_score.cpp',
    dependencies: [nae_core_dep, opencv_dep], install: true)

  # nae-cv-bench (issue 17): our metric vs a plain OpenCV implementation, same frame, same run.
  executable('nae-cv-bench', 'nae_cv_bench.cpp',
    dependencies: [nae_core_dep, opencv_dep])

  # nae-noise-eval (A): the paper's Table III on real photos, masked vs whole-image Immerkaer.
  nae_noise_eval_exe = executable('nae-noise-eval', 'nae_noise_eval.cpp',
    dependencies: [nae_core_dep, opencv_dep], install: true)
endif

# nae-bench (A): Google Benchmark timings of the metric terms and a memory-read floor.
nae_bench_benchmark_dep = dependency('benchmark', required: get_option('benchmarks'))
if nae_bench_benchmark_dep.found()
  executable('nae-bench', 'nae_bench.cpp',
    dependencies: [nae_core_dep, nae_bench_benchmark_dep])
endif

# nae-eval (E): score an exposure x gain sweep (dataset directory or simulated) with every
# metric and baseline; prints each metric's selection, writes CSV + PNG surfaces.
if have_opencv
  nae_eval_exe = executable('nae-eval', 'nae_eval.cpp',
    dependencies: [nae_sim_dep], install: true)
endif

# nae-robust-eval (F, issue 9): optimum of noise-aware / gradient / noise-aware-robust per
# scene brightness and the fraction of pixels within 1 DN of the noiseless render there.
executable('nae-robust-eval', 'nae_robust_eval.cpp',
  dependencies: [nae_sim_dep])

# nae-task-eval (issue 8): ORB task-level check (paper Table II) of the frame each metric
# selects from its sweep, or each controller converges to (--closed-loop).
if have_opencv_features
  nae_task_eval_exe = executable('nae-task-eval', 'nae_task_eval.cpp',
    dependencies: [nae_task_dep], install: true)
endif

# nae-uvc-cam (issue 16): an emulated UVC webcam behind the camera simulator, the USB
# device side of QEMU's usb-redir on a unix socket (the uvcvideo VM test).  Optional:
# needs libusbredirparser-dev (scripts/deps vm).
nae_uvc_cam_usbredir_dep = dependency('libusbredirparser-0.5', required: get_option('usbredir'))
if nae_uvc_cam_usbredir_dep.found()
  nae_uvc_cam_exe = executable('nae-uvc-cam', 'nae_uvc_cam.cpp',
    dependencies: [nae_uvc_dep, nae_uvc_cam_usbredir_dep])
endif
