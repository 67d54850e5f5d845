# sources of src/control are appended by this file
nae_core_sources += files('controller.cpp', 'nelder_mead_controller.cpp', 'mean_brightness_controller.cpp')
nae_core_sources += files('gradient_ascent_controller.cpp')  # zhang2017-style baseline (issue 8)
# ladder search (issue 15) and its pieces
nae_core_sources += files('exposure_split.cpp', 'score_spread.cpp', 'scene_watch.cpp', 'ladder_search_controller.cpp')
# silent clamping of sources that report nothing (issue 16)
nae_core_sources += files('response_watch.cpp', 'delay_watch.cpp', 'gain_scale_watch.cpp')
