package jointlimits_test

import (
	"context"
	"fmt"
	"log"

	"google.golang.org/grpc/codes"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
)

// Checking and clamping one frame against a stored set.
func Example() {
	ctx := context.Background()
	c, err := jointlimits.Dial("127.0.0.1:50051")
	if err != nil {
		log.Fatal(err)
	}
	defer c.Close()
	// One frame of the bundled skeleton's 14 joints, all at the identity.
	var frame []float32
	for j := 0; j < 14; j++ {
		frame = append(frame, 0, 0, 0, 1)
	}
	r, err := c.EvaluateRotations(ctx, "human_skeleton", 1, frame,
		jointlimits.EvaluateOptions{Clamp: true, ReportExcess: true})
	switch jointlimits.Code(err) {
	case codes.OK:
		fmt.Println(r.GetViolatingFrames(), "violating frames")
	case codes.NotFound:
		fmt.Println("no such set")
	default:
		log.Fatal(err)
	}
}
