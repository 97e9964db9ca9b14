vantage_test(pomdp_test SOURCES pomdp_test.cpp LIBS vantage_pomdp)
