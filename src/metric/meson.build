# sources of src/metric are appended by this file
nae_core_sources += files('plane_scan.cpp', 'noise_estimator.cpp', 'quality_metric.cpp')
nae_core_sources += files('baseline_metrics.cpp')  # baselines (issue 8)
nae_core_sources += files('pca_noise_estimator.cpp')  # patch-PCA noise estimator (issue 3 stretch)
nae_core_sources += files('matlab_reference.cpp')  # the authors' MATLAB, exactly (issue 14)
nae_core_sources += files('hold_watch.cpp')  # cheap hold-state scene watch (issue 17)
