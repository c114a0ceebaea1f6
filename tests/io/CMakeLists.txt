ptzmr_add_test(csv_test SRCS csv_test.cc LIBS ptzmr_io)
ptzmr_add_test(atomic_file_test SRCS atomic_file_test.cc LIBS ptzmr_io)
ptzmr_add_test(dataset_test SRCS dataset_test.cc LIBS ptzmr_io)
