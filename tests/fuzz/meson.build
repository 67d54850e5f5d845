# libFuzzer targets (-Dfuzzing=true, clang only; the top meson.build adds the
# coverage flags).  Each is also a meson test (suite fuzz): a bounded session
# from the committed seed corpus, see run-fuzz.sh and docs/testing.md.
fuzz_link_args = ['-fsanitize=fuzzer']
fuzz_runner = find_program('run-fuzz.sh')
fuzz_corpus_root = meson.current_source_dir() / 'corpus'

fuzz_targets = {
  'fuzz_metric': [files('fuzz_metric.cpp'), [nae_core_dep]],
  'fuzz_controller': [files('fuzz_controller.cpp'), [nae_core_dep]],
}

# The element's frame path needs GStreamer's video library (not the plugin).
fuzz_gst_video_dep = dependency('gstreamer-video-1.0', version: '>= 1.20', include_type: 'system',
                                required: false)
if fuzz_gst_video_dep.found()
  fuzz_targets += {
    'fuzz_frame': [files('fuzz_frame.cpp', '../../gst/nae-frame.cpp'),
                   [nae_core_dep, fuzz_gst_video_dep]],
  }
endif

fuzz_exes = []
foreach name, spec : fuzz_targets
  exe = executable(name, spec[0],
    include_directories: include_directories('../../gst'),
    dependencies: spec[1],
    link_args: fuzz_link_args)
  test(name, fuzz_runner,
    args: [exe, fuzz_corpus_root / name, meson.current_build_dir() / name + '-run'],
    # fuzz_frame needs no plugin: scan none, and keep the registry in the build tree.
    env: {'GST_PLUGIN_SYSTEM_PATH_1_0': '', 'GST_PLUGIN_PATH_1_0': '',
          'GST_REGISTRY_1_0': meson.current_build_dir() / 'registry-fuzz.bin'},
    suite: 'fuzz', timeout: 300)
  fuzz_exes += exe
endforeach
# `meson compile -C BUILDDIR fuzz` builds the targets only (scripts/test).
alias_target('fuzz', fuzz_exes)
